"""Export time of `graphsim fmu`, and the paper-forward run through FMPy (model exchange
with CVode, co-simulation with graphsim's integrator inside each step) beside graphsim's
own run, in one run of this script, with the ratios.

    python tests/fmpy/bench_fmus.py target/release/graphsim

(Run it from the repository root, inside `unshare -n` like every command that derives.)
"""

import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from fmpy import simulate_fmu

GRAPHSIM = sys.argv[1]
REPEATS = 21


def timed(function, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def export(build_dir, fmu, scenario="paper-forward"):
    start = time.perf_counter()
    subprocess.run([GRAPHSIM, "fmu", "torque_converter", "--scenario", scenario, "-o", fmu,
                    "--build-dir", build_dir], check=True, capture_output=True)
    return time.perf_counter() - start


def graphsim_run(rtol):
    out = subprocess.run([GRAPHSIM, "simulate", "torque_converter", "--scenario", "paper-forward",
                          "--rtol", str(rtol), "--repeat", "401"], check=True, capture_output=True, text=True)
    per_run = re.search(r"([0-9.]+) ms per run", out.stdout + out.stderr)
    return float(per_run.group(1)) / 1000


def main():
    work = tempfile.mkdtemp(prefix="graphsim-fmu-bench-")
    fmu = f"{work}/tc.fmu"
    cold = export(f"{work}/build", fmu)
    warm = export(f"{work}/build", fmu)
    rebuilt = export(f"{work}/build", f"{work}/braking.fmu", "engine-braking")
    rebuilt_again = export(f"{work}/build", fmu)
    size = os.path.getsize(fmu)
    stop_time = 17.214382
    ramp = np.array([(0, 200, -500), (5, 510, -500), (stop_time, 510, -500)],
                    dtype=[("time", float), ("pump_torque", float), ("turbine_torque", float)])
    rows = []
    for rtol in (1e-5, 1e-8):
        me, _ = timed(lambda: simulate_fmu(fmu, fmi_type="ModelExchange", stop_time=stop_time, input=ramp,
                                           relative_tolerance=rtol, output_interval=1e-2))
        cs, _ = timed(lambda: simulate_fmu(fmu, fmi_type="CoSimulation", stop_time=stop_time, input=ramp,
                                           relative_tolerance=rtol, output_interval=1e-2))
        own = graphsim_run(rtol)
        rows.append((rtol, me, cs, own))
    print(f"export, first (graphsim-core compiled for the FMU crates): {cold:.1f} s")
    print(f"export, again into the same build directory (derivation, code generation, cargo finding the binary up to date, zip): {warm:.1f} s")
    print(f"export with the FMU crate rebuilt (another scenario, then this one again): {rebuilt:.1f} s, {rebuilt_again:.1f} s")
    print(f"the FMU: {size} bytes")
    print("paper-forward to the stop time, outputs every 0.01 s (FMPy) / every step (graphsim):")
    for rtol, me, cs, own in rows:
        print(f"  rtol {rtol:g}: FMPy ME {me * 1e3:.1f} ms, FMPy CS {cs * 1e3:.1f} ms, graphsim {own * 1e3:.3f} ms;"
              f" ME / graphsim {me / own:.0f}, CS / graphsim {cs / own:.0f}")
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
