"""The paper's Fig. 4 (pump and turbine speed against speed ratio) and Fig. 5
(efficiency against speed ratio) from the forward-flow launch, with matplotlib.

    python examples/paper_figures.py [OUTPUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import graphsim

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

run = graphsim.load("torque_converter").simulate(rtol=1e-8, atol=1e-10, output_step=0.01)
coupling = run.switches()[0]
ratio = run["speed_ratio"]
at_coupling = ratio[run.t >= coupling.time][0]
print(f"coupling point: t = {coupling.time:.3f} s, speed ratio {at_coupling:.4f}")

fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(ratio, run["omega_p"], label="pump $\\omega_p$")
ax.plot(ratio, run["omega_t"], label="turbine $\\omega_t$")
ax.axvline(at_coupling, color="0.6", linestyle="--", label="coupling point")
ax.set(xlabel="speed ratio $\\omega_t/\\omega_p$ [-]", ylabel="angular velocity [rad/s]",
       title="Fig. 4: pump and turbine speed against speed ratio")
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out / "fig4_speeds.png", dpi=120)

fig, ax = plt.subplots(figsize=(6.4, 4.2))
ax.plot(ratio, run["efficiency"], color="C2")
ax.axvline(at_coupling, color="0.6", linestyle="--")
ax.set(xlabel="speed ratio $\\omega_t/\\omega_p$ [-]", ylabel="efficiency [-]",
       title="Fig. 5: efficiency against speed ratio")
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out / "fig5_efficiency.png", dpi=120)
print(f"wrote {out / 'fig4_speeds.png'} and {out / 'fig5_efficiency.png'}")
