"""The paper-forward run in scipy (solve_ivp, RK45) beside graphsim's, timed in one run.

The torque converter's equations are written here from the spec's section 3 (the same
free-stator, forward-flow equations as `generated/benches/support/hand_written.rs`,
which the generated code matches to 1e-9), with the stator clutch as a Python user
would model it: locked (omega_s held at 0, three states) until its reaction torque falls
to zero, then free (four states) until omega_s reaches 80 rad/s. The inputs' corner at
t = 5 s is a breakpoint, as graphsim's integrator treats it. The script checks that
scipy finds the unlock and the stop where graphsim does, then times both at the same
tolerances (RKF45 in graphsim, RK45 in scipy: both fifth-order pairs with a fourth-order
error estimate) and prints the ratio.

    python tests/scipy/bench_paper_forward.py target/release/graphsim
    python tests/scipy/bench_paper_forward.py --check target/debug/graphsim   # events only
"""

import re
import statistics
import subprocess
import sys
import tempfile
import time
from math import radians, tan

import numpy as np
import scipy
from scipy.integrate import solve_ivp

RTOL, ATOL = 1e-5, 1e-8

rho, Ip, It, Is = 840.0, 0.106, 0.89, 0.05
Rp, Rt, Rs = 0.115, 0.068, 0.088
Sp, St, Ss = 0.0003, 0.001, 0.001
tan_a = [tan(radians(a)) for a in (0.0, -58.0, 65.0)]
tan_b = [tan(radians(b)) for b in (-16.0, 48.0, -30.0)]
Cf, Csh, L, A = 0.2, 1.0, 0.8, 0.01

MASS = np.array(
    [
        [Ip, 0, 0, rho * Sp],
        [0, It, 0, rho * St],
        [0, 0, Is, rho * Ss],
        [rho * Sp, rho * St, rho * Ss, rho * L / A],
    ]
)
LOCKED = [0, 1, 3]
MASS_LOCKED = MASS[np.ix_(LOCKED, LOCKED)]
FRICTION = 0.5 * rho * Cf * sum(1 + t * t for t in tan_a)
SHOCK_ANGLE = [tan_a[2] - tan_b[0], tan_a[0] - tan_b[1], tan_a[1] - tan_b[2]]


def pump_torque(t):
    return 200.0 + (510.0 - 200.0) * min(max(t / 5.0, 0.0), 1.0)


def forcing(t, wp, wt, ws, flow):
    """f of M q' = f, and the stator's g_s (for its reaction when locked)."""
    v = flow / A
    g_p = rho * (Rp**2 * wp + Rp * v * tan_a[0] - Rs**2 * ws - Rs * v * tan_a[2])
    g_t = rho * (Rt**2 * wt + Rt * v * tan_a[1] - Rp**2 * wp - Rp * v * tan_a[0])
    g_s = rho * (Rs**2 * ws + Rs * v * tan_a[2] - Rt**2 * wt - Rt * v * tan_a[1])
    incidence = (
        Rs * (ws - wp) + v * SHOCK_ANGLE[0],
        Rp * (wp - wt) + v * SHOCK_ANGLE[1],
        Rt * (wt - ws) + v * SHOCK_ANGLE[2],
    )
    loss = FRICTION * v * v + 0.5 * rho * Csh * sum(x * x for x in incidence)
    f = np.array(
        [
            pump_torque(t) - g_p * flow,
            -500.0 - g_t * flow,
            -g_s * flow,
            g_p * wp + g_t * wt + g_s * ws - loss,
        ]
    )
    return f, g_s


def free(t, y):
    f, _ = forcing(t, *y)
    return np.linalg.solve(MASS, f)


def locked(t, y):
    f, _ = forcing(t, y[0], y[1], 0.0, y[2])
    return np.linalg.solve(MASS_LOCKED, f[LOCKED])


def reaction(t, y):
    """The clutch's torque on the stator that holds omega_s' = 0: it frees at zero."""
    qdot = locked(t, y)
    _, g_s = forcing(t, y[0], y[1], 0.0, y[2])
    return rho * Ss * qdot[2] + g_s * y[2]


reaction.terminal, reaction.direction = True, -1


def stop(t, y):
    return y[2] - 80.0


stop.terminal, stop.direction = True, 1


def run():
    """The whole scenario; returns the unlock time, the stop time and the steps."""
    steps = 0
    first = solve_ivp(locked, (0.0, 5.0), [280.0, 0.0, 0.13], method="RK45", rtol=RTOL, atol=ATOL)
    steps += first.t.size - 1
    held = solve_ivp(
        locked, (5.0, 60.0), first.y[:, -1], method="RK45", rtol=RTOL, atol=ATOL, events=reaction
    )
    steps += held.t.size - 1
    t_unlock, (wp, wt, flow) = held.t_events[0][0], held.y_events[0][0]
    freed = solve_ivp(
        free, (t_unlock, 60.0), [wp, wt, 0.0, flow], method="RK45", rtol=RTOL, atol=ATOL, events=stop
    )
    steps += freed.t.size - 1
    return t_unlock, freed.t_events[0][0], steps


def graphsim_run(cli, repeat):
    with tempfile.TemporaryDirectory() as out:
        printed = subprocess.run(
            [cli, "simulate", "torque_converter", "--scenario", "paper-forward", "--method", "rkf45",
             "--rtol", str(RTOL), "--atol", str(ATOL), "--repeat", str(repeat), "--out", f"{out}/run.csv"],
            check=True, capture_output=True, text=True, env={"SYMBOLICA_HIDE_BANNER": "1"},
        ).stdout
    switch = float(re.search(r"switch t = ([0-9.]+)", printed).group(1))
    stopped = float(re.search(r"stop +t = ([0-9.]+)", printed).group(1))
    per_run = float(re.search(r"([0-9.]+) ms per run", printed).group(1)) * 1e-3
    steps = re.search(r"(\d+) steps accepted, (\d+) rejected", printed).groups()
    return switch, stopped, per_run, steps


def main():
    args = sys.argv[1:]
    check_only = "--check" in args
    args = [a for a in args if a != "--check"]
    cli = args[0] if args else "target/release/graphsim"
    t_unlock, t_stop, steps = run()
    switch, stopped, graphsim_time, graphsim_steps = graphsim_run(cli, 1 if check_only else 401)
    # Both integrate the same equations to rtol 1e-5 (events located to their own
    # interpolants): the times agree to about 1e-4 s (measured 3e-4 s and 1e-4 s).
    assert abs(t_unlock - switch) < 1e-3, (t_unlock, switch)
    assert abs(t_stop - stopped) < 1e-3, (t_stop, stopped)
    if check_only:
        print(f"scipy RK45: unlock {t_unlock:.4f} s, stop {t_stop:.4f} s; graphsim: {switch:.4f} s, {stopped:.4f} s")
        return
    times = []
    for _ in range(11):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    scipy_time = statistics.median(times)
    print(f"numpy {np.__version__}, scipy {scipy.__version__}, Python {sys.version.split()[0]}")
    print(f"scipy RK45: unlock {t_unlock:.4f} s, stop {t_stop:.4f} s, {steps} steps, {scipy_time * 1e3:.2f} ms per run (median of 11)")
    print(f"graphsim RKF45: unlock {switch:.4f} s, stop {stopped:.4f} s, {graphsim_steps[0]} accepted + "
          f"{graphsim_steps[1]} rejected steps, {graphsim_time * 1e3:.4f} ms per run (over 401)")
    print(f"scipy / graphsim = {scipy_time / graphsim_time:.0f}")


if __name__ == "__main__":
    main()
