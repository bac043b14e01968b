"""03 - Continuation and the hysteresis width: the stick-slip cycles followed in v, stable and
unstable, past the linear critical speed to their fold.

The relative equilibrium turns unstable below v_c = 1.2476 (a subcritical Hopf point); the
stick-slip cycle born there lives on up to the fold near v = 2.113, so between the two both steady
sliding and stick-slip are stable: a brake that squeals keeps squealing while it speeds up.
Continues the cycles of the smooth (tanh) law by shooting, prints the Hopf, grazing and fold
speeds and the hysteresis width, and draws x1's range over a cycle against v (docs/continuation.md).

    python docs/examples/03_continuation_and_hysteresis.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import stickslip as ss

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "figures" / "examples"
out.mkdir(parents=True, exist_ok=True)

d = ss.continue_cycles(ss.Params(), v_min=0.8, v_max=2.5, law="tanh", start="hopf")
print(f"Hopf {d.hopf_speed:.4f}, grazing {d.grazing_speed:.4f}, fold {d.fold_speed:.4f}")
print(f"hysteresis width (fold - Hopf): {d.hysteresis_width:.4f}")

fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
for b in d.branches:
    style = dict(color="C0" if b.stable else "C3", ls="-" if b.stable else "--")
    for run in b.monotone_runs():
        pts = [b.points[i] for i in run]
        v = [p.v for p in pts]
        ax.plot(v, [p.x1_max for p in pts], **style)
        ax.plot(v, [p.x1_min for p in pts], **style)
ax.plot([], [], color="C0", label="stable cycle (x1 max and min)")
ax.plot([], [], color="C3", ls="--", label="unstable cycle")
for name, v, colour in (("Hopf", d.hopf_speed, "k"), ("fold", d.fold_speed, "purple")):
    ax.axvline(v, color=colour, ls=":", lw=1)
    ax.annotate(f" {name} {v:.4f}", (v, 0.9), xycoords=("data", "axes fraction"), fontsize=8, color=colour)
ax.axvspan(
    d.hopf_speed, d.fold_speed, color="0.9", zorder=0, label=f"hysteresis: width {d.hysteresis_width:.3f}"
)
ax.set_xlabel("disc speed v (dimensionless)")
ax.set_ylabel("x1 over a cycle (dimensionless)")
ax.legend(loc="lower left", fontsize=8)
ax.set_title("Stick-slip cycles of the tanh law, continued in v", loc="left")
fig.savefig(out / "03_continuation.png", dpi=110)
print(f"figure: {out / '03_continuation.png'}")
