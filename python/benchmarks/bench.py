"""Python's cost over Rust's for one run, and a sweep's throughput on local threads, on a
Dask LocalCluster and in the CLI, measured in one process (BENCHMARKS.md).

    python python/benchmarks/bench.py [--cli target/release/graphsim]

Needs the package installed (pip install ./python), dask[distributed] for the cluster
and the loopback interface up.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import graphsim


def overhead(rounds=15, runs=200):
    """Median per-run time of Model.simulate and of the same run timed inside Rust,
    in interleaved rounds so that both see the same machine state."""
    tc = graphsim.load("torque_converter")
    tc.simulate("paper-forward")
    tc._native.time_native_runs("paper-forward", 20)
    python, rust = [], []
    for _ in range(rounds):
        started = time.perf_counter()
        for _ in range(runs):
            tc.simulate("paper-forward")
        python.append((time.perf_counter() - started) / runs)
        rust.append(statistics.median(tc._native.time_native_runs("paper-forward", runs)))
    return statistics.median(python), statistics.median(rust)


def grid():
    return {
        "Rp": np.linspace(0.11, 0.12, 10),
        "Rt": np.linspace(0.11, 0.12, 10),
        "alpha_s": np.linspace(-0.9, -0.7, 10),
    }


def sweeps(cli):
    import distributed

    tc = graphsim.load("torque_converter")
    results = {}
    graphsim.sweep(tc, "paper-forward", {"Rp": [0.115]})  # pandas imported, pool warm
    started = time.perf_counter()
    local = graphsim.sweep(tc, "paper-forward", grid())
    results["local threads (2)"] = time.perf_counter() - started
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None, silence_logs=40
    ) as cluster, distributed.Client(cluster) as client:
        graphsim.sweep(tc, "paper-forward", {"Rp": [0.115]}, client=client)  # workers warm
        started = time.perf_counter()
        remote = graphsim.sweep(tc, "paper-forward", grid(), client=client)
        results["Dask LocalCluster (2 workers x 1 thread)"] = time.perf_counter() - started
    assert remote.equals(local)
    if cli:
        with tempfile.TemporaryDirectory() as tmp:
            command = [
                cli, "sweep", "torque_converter", "--scenario", "paper-forward",
                "--param", "Rp=0.11:0.12:10", "--param", "Rt=0.11:0.12:10",
                "--param", "alpha_s=-0.9:-0.7:10", "--out", str(Path(tmp) / "s.csv"),
            ]
            started = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            results["CLI graphsim sweep (2 threads, whole process)"] = time.perf_counter() - started
    return len(local), results


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--cli", help="the graphsim CLI, for the sweep's comparison")
    args = parser.parse_args()
    python, rust = overhead()
    print(f"numpy {np.__version__}, Python {sys.version.split()[0]}")
    print("| torque_converter paper-forward, one run | time |")
    print("|---|---|")
    print(f"| Model.simulate from Python | {python * 1e6:.1f} µs |")
    print(f"| the same run timed inside Rust | {rust * 1e6:.1f} µs |")
    print(f"| Python over Rust | {100 * (python / rust - 1):+.1f} % |")
    runs, results = sweeps(args.cli)
    print()
    print(f"| {runs}-run sweep of paper-forward | wall | runs/s |")
    print("|---|---|---|")
    for name, seconds in results.items():
        print(f"| {name} | {seconds:.3f} s | {runs / seconds:.0f} |")


if __name__ == "__main__":
    main()
