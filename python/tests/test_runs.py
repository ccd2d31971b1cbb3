"""Runs from Python against the CLI's CSV for the same settings."""

import numpy as np
import pytest

import graphsim
from conftest import ROOT

SCENARIOS = [
    (name, scenario)
    for name in graphsim.BUILTIN_MODELS
    for scenario in graphsim.load(name).scenarios
]


def assert_same_run(run, frame, rtol, leaving_out=()):
    assert len(run) == len(frame)
    np.testing.assert_allclose(run.t, frame["t"], rtol=rtol, atol=0)
    for name in run.outputs:
        if name in leaving_out:
            continue
        scale = max(1.0, float(np.max(np.abs(frame[name]))))
        np.testing.assert_allclose(run[name], frame[name], rtol=0, atol=rtol * scale, err_msg=name)
    assert list(run.modes) == list(frame["mode"])


# Outputs that are a ratio of two powers. The converter's efficiency divides by the pump
# shaft's power, which in the driveline's throttle trace passes through zero (lifting to
# coast) and stays small beside the turbine's: there the ratio magnifies a difference in
# the last digits of the states without bound. Runs that took different steps are compared
# on every other output (the states, the engine's torque, the power balance's terms); runs
# of the same path are compared on the ratios too.
RATIOS = ("efficiency",)


@pytest.mark.parametrize("model,scenario", SCENARIOS)
def test_generated_runs_equal_the_cli(model, scenario, cli, read_csv, tmp_path):
    cli("simulate", model, "--scenario", scenario, "--out", tmp_path / "run.csv")
    run = graphsim.load(model).simulate(scenario)
    assert run.scenario == scenario
    assert_same_run(run, read_csv(tmp_path / "run.csv"), 1e-12)


@pytest.mark.parametrize("model,scenario", SCENARIOS)
def test_interpreted_runs_equal_the_cli(model, scenario, cli, read_csv, tmp_path):
    model_ir = graphsim.load(model, interpreted=True)
    assert model_ir.path == "interpreted"
    cli("simulate", model, "--scenario", scenario, "--interpreted", "--out", tmp_path / "ir.csv")
    assert_same_run(model_ir.simulate(scenario), read_csv(tmp_path / "ir.csv"), 1e-12)
    # Against the generated code, on a grid, to the size of the run's own error: the two
    # right-hand sides differ in the last bits, which may tip a step-size decision, and
    # the runs then differ by the integration error (measured: up to 0.8 rtol at rtol
    # 1e-10, 0.05 rtol at the driveline trace's 1e-6). So 10 rtol at 1e-10, and 1e-6 at
    # the scenarios' own tolerances (1e-6 to 1e-5).
    t_end = graphsim.load(model).scenarios[scenario].t_end
    step = t_end / 200
    for tolerance, agreement in ((None, 1e-6), (1e-10, 1e-9)):
        flags = [] if tolerance is None else ["--rtol", tolerance, "--atol", tolerance / 100]
        settings = {} if tolerance is None else {"rtol": tolerance, "atol": tolerance / 100}
        cli("simulate", model, "--scenario", scenario, "--output-step", step, *flags, "--out", tmp_path / "gen.csv")
        run = model_ir.simulate(scenario, output_step=step, **settings)
        assert_same_run(run, read_csv(tmp_path / "gen.csv"), agreement, leaving_out=RATIOS)


def test_settings_reach_the_run(cli, read_csv, tmp_path):
    cli(
        "simulate", "torque_converter", "--scenario", "paper-forward", "--method", "dopri5",
        "--rtol", "1e-8", "--atol", "1e-10", "--output-step", "0.01", "--out", tmp_path / "run.csv",
    )
    run = graphsim.load("torque_converter").simulate(
        "paper-forward", method="dopri5", rtol=1e-8, atol=1e-10, output_step=0.01
    )
    assert_same_run(run, read_csv(tmp_path / "run.csv"), 1e-12)
    # The paper's coupling point (README's table), from the run's events.
    coupling = run.switches()[0]
    assert coupling.element == "22" and coupling.from_mode.startswith("22=locked")
    assert abs(coupling.time - 7.858) < 1e-3


def test_the_cli_overrides_are_pythons(cli, read_csv, tmp_path):
    # The command: one parameter, one initial value and the end time, through the
    # CLI's flags and through Python's keywords, into the same run to the last digit.
    cli(
        "simulate", "torque_converter", "--scenario", "paper-forward", "--param", "Sp=0.00033",
        "--initial", "Q=0.12", "--t-end", "9", "--out", tmp_path / "run.csv",
    )
    tc = graphsim.load("torque_converter")
    run = tc.simulate("paper-forward", params={"Sp": 0.00033}, initial={"Q": 0.12}, t_end=9)
    frame = read_csv(tmp_path / "run.csv")
    assert_same_run(run, frame, 1e-12)
    # The values took: the run starts at Q = 0.12 and ends at 9 s (before the stop at
    # 17.2 s); S_p enters the fluid's inertia round the pump, so the energy stored at
    # the start (the same speeds and flow) differs from the nominal S_p's by far more than
    # rounding (0.85 J of 4648 J).
    assert frame["Q"].iloc[0] == 0.12 and frame["t"].iloc[-1] == 9
    nominal = tc.simulate("paper-forward", initial={"Q": 0.12}, t_end=9)
    assert abs(run["stored_energy"][0] - nominal["stored_energy"][0]) > 0.5
    # An input held by the CLI is Python's constant input.
    cli(
        "simulate", "torque_converter", "--scenario", "paper-forward", "--input", "pump_torque=400",
        "--t-end", "2", "--out", tmp_path / "held.csv",
    )
    held = tc.simulate("paper-forward", inputs={"pump_torque": 400.0}, t_end=2)
    assert_same_run(held, read_csv(tmp_path / "held.csv"), 1e-12)


def test_a_model_of_components_runs_by_its_dotted_names(cli, read_csv, tmp_path):
    # Two instances of one component file: their parts are `first.omega`, `second.I` and
    # the input left unbound, `second.tau`, in Python's keywords and the run's columns as
    # on the CLI's flags, and the two agree.
    path = str(ROOT / "models" / "components" / "two_disks.toml")
    cli(
        "simulate", path, "--scenario", "spin-up", "--param", "second.I=1.2",
        "--initial", "first.omega=0.5", "--input", "second.tau=0.2", "--t-end", "1",
        "--out", tmp_path / "run.csv",
    )
    model = graphsim.load(path)
    assert {"first.I", "second.I", "k_shaft"} <= set(model.parameters)
    assert "second.tau" in model.inputs
    run = model.simulate(
        "spin-up", params={"second.I": 1.2}, initial={"first.omega": 0.5},
        inputs={"second.tau": 0.2}, t_end=1,
    )
    assert run["first.omega"][0] == 0.5
    assert_same_run(run, read_csv(tmp_path / "run.csv"), 1e-12)
    with pytest.raises(graphsim.UnknownNameError) as misspelt:
        model.simulate("spin-up", params={"second.II": 1.0})
    assert misspelt.value.suggestion == "second.I"


def test_the_default_scenario_is_the_first():
    tc = graphsim.load("torque_converter")
    assert tc.simulate().scenario == next(iter(tc.scenarios)) == "paper-forward"


def test_a_run_describes_itself():
    run = graphsim.load("torque_converter").simulate("paper-forward")
    assert run.outputs[:4] == ["omega_p", "omega_t", "omega_s", "Q"]
    assert run["omega_t"].dtype == np.float64 and run["omega_t"].shape == run.t.shape
    assert run.stats.accepted_steps > 0 and run.stats.rate_evaluations > run.stats.accepted_steps
    assert run.events[-1].element is None  # the stop
    assert np.all(np.diff(run.t) >= 0)
    frame = run.to_pandas()
    assert list(frame.columns) == ["t", *run.outputs, "mode"]
    assert frame["omega_p"].iloc[-1] == run.final("omega_p")
    # The run stops where omega_s reaches 80, located to the run's tolerance.
    assert abs(run.final("omega_s") - 80) < 1e-4


def test_parameters_and_initial_values_change_one_run_only():
    tc = graphsim.load("torque_converter")
    nominal = tc.simulate("paper-forward")
    changed = tc.simulate("paper-forward", params={"Rp": 0.12}, initial={"omega_p": 300})
    assert changed["omega_p"][0] == 300
    assert changed.final("omega_t") != nominal.final("omega_t")
    again = tc.simulate("paper-forward")
    np.testing.assert_array_equal(again["omega_t"], nominal["omega_t"])
    assert tc.parameters["Rp"].value != 0.12
