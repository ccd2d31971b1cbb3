"""Sensitivities, the characteristic and sweeps against the CLI's."""

import re

import numpy as np
import pandas as pd

import graphsim

TC = graphsim.load("torque_converter")


def test_sensitivities_equal_the_cli(cli, read_csv, tmp_path):
    cli(
        "sensitivity", "torque_converter", "--scenario", "paper-forward",
        "--params", "Rp,alpha_s", "--out", tmp_path / "s.csv",
    )
    frame = read_csv(tmp_path / "s.csv")
    run = TC.sensitivity(["Rp", "alpha_s"], "paper-forward")
    assert "d(omega_t)/d(Rp)" in run.outputs
    assert len(run) == len(frame)
    for name in run.outputs:
        scale = max(1.0, float(np.max(np.abs(frame[name]))))
        np.testing.assert_allclose(run[name], frame[name], rtol=0, atol=1e-12 * scale, err_msg=name)
    np.testing.assert_array_equal(run.sensitivity("omega_t", "Rp"), run["d(omega_t)/d(Rp)"])


def test_the_characteristic_equals_the_cli(cli, read_csv, tmp_path):
    printed = cli("characteristic", "torque_converter", "--out", tmp_path / "c.csv")
    frame = read_csv(tmp_path / "c.csv")
    ch = TC.characteristic()
    assert len(ch) == len(frame)
    columns = {
        "speed_ratio": "speed_ratio",
        "torque_ratio": "torque_ratio",
        "capacity_factor": "capacity_factor_rpm_per_sqrt_Nm",
        "efficiency": "efficiency",
        "input_torque": "input_torque",
        "output_torque": "output_torque",
    }
    for ours, theirs in columns.items():
        np.testing.assert_allclose(getattr(ch, ours), frame[theirs], rtol=1e-12, atol=1e-12, err_msg=ours)
    # The stall point is the first row; the coupling point is the CLI's.
    assert ch.stall["speed_ratio"] == 0.0
    assert ch.stall["torque_ratio"] == frame["torque_ratio"][0]
    assert ch.stall["capacity_factor"] == frame["capacity_factor_rpm_per_sqrt_Nm"][0]
    coupling = float(re.search(r"at speed ratio ([0-9.]+) the operating mode changes", printed).group(1))
    assert abs(ch.coupling_point - coupling) < 1e-6
    assert list(ch.mode) == list(frame["mode"])
    # A converter multiplies torque at stall and loses it at coupling.
    assert ch.stall["torque_ratio"] > 2 and 0 < ch.efficiency.max() < 1
    assert list(ch.to_pandas().columns[:3]) == ["speed_ratio", "torque_ratio", "capacity_factor"]


def test_a_local_sweep_equals_the_cli_sweep(cli, read_csv, tmp_path):
    cli(
        "sweep", "torque_converter", "--scenario", "paper-forward",
        "--param", "Rp=0.11:0.12:3", "--param", "Rt=0.10:0.12:3",
        "--report", "omega_t,speed_ratio", "--out", tmp_path / "sweep.csv",
    )
    theirs = read_csv(tmp_path / "sweep.csv")
    ours = graphsim.sweep(
        TC, "paper-forward",
        {"Rp": np.linspace(0.11, 0.12, 3), "Rt": np.linspace(0.10, 0.12, 3)},
        report=["omega_t", "speed_ratio"],
    )
    assert list(ours.columns) == list(theirs.columns)
    assert len(ours) == 9
    for column in theirs.columns:
        if not pd.api.types.is_numeric_dtype(theirs[column]):
            assert list(ours[column].fillna("")) == list(theirs[column].fillna("")), column
        else:
            np.testing.assert_allclose(ours[column], theirs[column], rtol=1e-12, err_msg=column)


def test_samples_run_one_per_row():
    draws = np.random.default_rng(7).normal(0.115, 0.002, size=12)
    frame = graphsim.sweep(TC, "paper-forward", graphsim.samples(Rp=draws), report=["omega_t"])
    assert list(frame["Rp"]) == list(draws)
    single = TC.simulate("paper-forward", params={"Rp": float(draws[5])})
    assert frame["final_omega_t"][5] == single.final("omega_t")
    as_dict = graphsim.sweep(TC, "paper-forward", pd.DataFrame({"Rp": draws}), as_frame=False)
    np.testing.assert_array_equal(as_dict["final_omega_t"], frame["final_omega_t"])
