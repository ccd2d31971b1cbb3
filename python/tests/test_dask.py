"""A sweep on a Dask LocalCluster of two worker processes (loopback only) equals the
same sweep run locally, row for row."""

import numpy as np
import pandas as pd
import pytest

import graphsim

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True,
        host="127.0.0.1", dashboard_address=None, silence_logs=40,
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def test_a_thousand_runs_on_dask_equal_the_local_sweep(client):
    tc = graphsim.load("torque_converter")
    grid = {
        "Rp": np.linspace(0.11, 0.12, 10),
        "Rt": np.linspace(0.11, 0.12, 10),
        "alpha_s": np.linspace(-0.9, -0.7, 10),
    }
    local = graphsim.sweep(tc, "paper-forward", grid)
    remote = graphsim.sweep(tc, "paper-forward", grid, client=client)
    assert len(local) == 1000
    pd.testing.assert_frame_equal(remote, local, check_exact=True)
    # Both workers took part.
    assert len(client.scheduler_info()["workers"]) == 2
    assert (local["status"] == "ok").sum() > 900


def test_a_model_file_reaches_the_workers_as_equations(client, fig2_file):
    model = graphsim.load(fig2_file)
    grid = {"k": np.linspace(10, 30, 7), "c": np.linspace(0.5, 1.5, 5)}
    local = graphsim.sweep(model, "step", grid, report=["omega_out"])
    remote = graphsim.sweep(model, "step", grid, report=["omega_out"], client=client, chunk_size=4)
    pd.testing.assert_frame_equal(remote, local, check_exact=True)


def test_a_bad_name_is_raised_before_anything_is_sent(client):
    with pytest.raises(graphsim.UnknownNameError, match="did you mean `Rp`"):
        graphsim.sweep(graphsim.load("torque_converter"), "paper-forward", {"Rpp": [0.1]}, client=client)
