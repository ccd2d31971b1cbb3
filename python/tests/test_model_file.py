"""A model file: derived once, run interpreted, its equations saved and run in a fresh
process that never starts symbolica."""

import math
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import graphsim


def closed_form(t, I=0.5, k=20.0, c=0.8, F=2.0, t0=0.1):
    """The step response ω(t) of I θ'' + c θ' + k θ = F·H(t − t0) from rest."""
    s = np.clip(t - t0, 0.0, None)
    a = c / (2 * I)
    wd = math.sqrt(k / I - a * a)
    return F / (I * wd) * np.exp(-a * s) * np.sin(wd * s)


def test_a_model_file_runs_interpreted_and_matches_the_closed_form(fig2_file):
    model = graphsim.load(fig2_file)
    assert model.path == "interpreted" and model.name == "fig2_file"
    assert set(model.parameters) == {"I", "k", "c"}
    assert model.parameters["k"].unit == "N*m/rad"
    run = model.simulate("step", output_step=0.01)
    np.testing.assert_allclose(run["omega_out"], closed_form(run.t), atol=1e-7)


def test_saved_equations_run_the_same_in_a_fresh_process_without_symbolica(fig2_file, tmp_path):
    model = graphsim.load(fig2_file)
    expected = model.simulate("step", params={"c": 1.1})
    saved = tmp_path / "fig2.equations.json"
    model.save_equations(saved)
    lock = tmp_path / "lock" / "symbolica.lock"
    script = textwrap.dedent(
        f"""
        import numpy as np, graphsim
        m = graphsim.load_equations({str(saved)!r})
        assert m.path == "interpreted"
        run = m.simulate("step", params={{"c": 1.1}})
        np.savez({str(tmp_path / "fresh.npz")!r}, t=run.t, omega=run["omega_out"])
        """
    )
    env = dict(os.environ, GRAPHSIM_SYMBOLICA_LOCK=str(lock))
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    # Deriving would have taken the lock first (creating its directory's file) and said
    # so on stderr: neither happened.
    assert not lock.exists()
    assert "symbolica" not in done.stderr
    fresh = np.load(tmp_path / "fresh.npz")
    np.testing.assert_array_equal(fresh["t"], expected.t)
    np.testing.assert_array_equal(fresh["omega"], expected["omega_out"])


def test_an_interpreted_model_pickles_with_its_equations(fig2_file):
    model = graphsim.load(fig2_file)
    copy = pickle.loads(pickle.dumps(model))
    assert copy.path == "interpreted" and copy.name == model.name
    np.testing.assert_array_equal(copy.simulate("step")["omega_out"], model.simulate("step")["omega_out"])


def test_a_generated_model_pickles_by_name():
    data = pickle.dumps(graphsim.load("rotational_msd"))
    assert len(data) < 200
    assert pickle.loads(data).path == "generated"


def test_the_execution_variable_keeps_the_interpreter_or_compiles_the_tapes(fig2_file, monkeypatch):
    runs = {}
    for execution in ["interpreted", "compiled"]:
        monkeypatch.setenv("GRAPHSIM_EXECUTION", execution)
        model = graphsim.load(fig2_file)
        assert model.execution == execution
        # Three tight runs: past the 5000 evaluations after which a tape is compiled.
        for _ in range(3):
            run = model.simulate("step", rtol=1e-12, atol=1e-14)
        assert run.stats.rate_evaluations * 3 > 5000
        runs[execution] = run
    np.testing.assert_array_equal(runs["compiled"].t, runs["interpreted"].t)
    np.testing.assert_array_equal(runs["compiled"]["omega_out"], runs["interpreted"]["omega_out"])
    monkeypatch.delenv("GRAPHSIM_EXECUTION")
    assert graphsim.load(fig2_file).execution == "compiled"
    assert graphsim.load("rotational_msd").execution is None
    monkeypatch.setenv("GRAPHSIM_EXECUTION", "jit")
    expected = "GRAPHSIM_EXECUTION is \"jit\": it may be `compiled` (the default) or `interpreted`"
    for load in [lambda: graphsim.load(fig2_file), lambda: graphsim.load("rotational_msd", interpreted=True)]:
        with pytest.raises(graphsim.SettingError) as refused:
            load()
        assert expected in str(refused.value)


def test_to_toml_reads_back_to_the_same_model(fig2_file, tmp_path):
    model = graphsim.load(fig2_file)
    again = tmp_path / "again.toml"
    again.write_text(model.to_toml())
    run_a = model.simulate("step")
    run_b = graphsim.load(again).simulate("step")
    np.testing.assert_array_equal(run_a["omega_out"], run_b["omega_out"])


def test_a_derivation_queues_for_the_symbolica_lock_and_says_for_whom(tmp_path, capfd, monkeypatch):
    from conftest import FIG2

    lock = tmp_path / "symbolica.lock"
    monkeypatch.setenv("GRAPHSIM_SYMBOLICA_LOCK", str(lock))
    derived_before = tmp_path / "derived.toml"
    derived_before.write_text(FIG2.replace('name = "fig2_file"', 'name = "derived_before"'))
    graphsim.load(derived_before)
    queued = tmp_path / "queued.toml"
    queued.write_text(FIG2.replace('name = "fig2_file"', 'name = "queued"'))
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import fcntl, os, time
            f = open({str(lock)!r}, "a+")
            fcntl.flock(f, fcntl.LOCK_EX)
            f.seek(0); f.truncate(); f.write(str(os.getpid())); f.flush()
            print("held", flush=True)
            time.sleep(30)
        """)],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        capfd.readouterr()
        # Derived once per process: the same model again needs no lock.
        assert graphsim.load(derived_before, lock_timeout=0.2).path == "interpreted"
        with pytest.raises(graphsim.LockTimeout) as caught:
            graphsim.load(queued, lock_timeout=0.3)
        assert caught.value.holder == holder.pid
        assert f"process {holder.pid}" in capfd.readouterr().err
    finally:
        holder.kill()
        holder.wait()


def test_runs_release_the_gil():
    import threading

    tc = graphsim.load("torque_converter")
    grid = {"Rp": np.linspace(0.11, 0.12, 1000)}
    done = threading.Event()
    worker = threading.Thread(target=lambda: (graphsim.sweep(tc, "paper-forward", grid, threads=1), done.set()))
    worker.start()
    spins = 0
    while not done.is_set():
        spins += 1
    worker.join()
    # A run of ~0.25 ms a thousand times: the loop above turns millions of times while
    # the sweep runs, unless the sweep held the GIL throughout.
    assert spins > 100_000
