"""02 - Stability and the Campbell diagram: the paper's eigenvalues at v = 1 and v = 2 and the
critical speed (Section 2.2).

Prints the friction-driven x mode's eigenvalue at v = 1 (unstable, Re > 0) and v = 2 (stable),
the critical speed where it crosses, and draws every oscillating mode's growth rate and frequency
against v.

    python docs/examples/02_stability_and_campbell.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import stickslip as ss

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "figures" / "examples"
out.mkdir(parents=True, exist_ok=True)

params = ss.Params()
for v in (1.0, 2.0):
    lam = ss.eig(params, v=v).eigenvalues
    x_mode = ss.x_mode(params, lam)  # the eigenvalue nearest the pads' x frequency
    print(f"v = {v:g}: x mode lambda = {x_mode.real:+.4f} {x_mode.imag:+.4f}i "
          f"({'unstable' if x_mode.real > 0 else 'stable'})")  # fmt: skip
v_c = ss.critical_speed(params)
print(f"critical speed v_c = {v_c:.4f} (the paper: 1.25)")

c = ss.campbell(params, np.linspace(0.2, 2.5, 47))
fig, (ax_g, ax_f) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5), constrained_layout=True)
colours = {name: f"C{k}" for k, name in enumerate(dict.fromkeys(c.names))}  # the pads' modes come in pairs
for j, name in enumerate(c.names):
    first = c.names.index(name) == j
    ax_g.plot(c.v, c.growth[:, j], color=colours[name], label=name if first else None)
    ax_f.plot(c.v, c.frequency[:, j], color=colours[name])
for ax in (ax_g, ax_f):
    ax.axvline(v_c, color="0.3", ls=":", lw=1)
ax_g.annotate(" v_c: the x mode turns stable", (v_c, ax_g.get_ylim()[1] * 0.8), fontsize=8)
ax_g.axhline(0.0, color="0.5", lw=0.8)
ax_g.set_ylabel("growth rate Re(λ) (1/unit)")
ax_f.set_ylabel("frequency Im(λ)/2π (cycles/unit)")
ax_f.set_xlabel("disc speed v (dimensionless)")
ax_g.legend(fontsize=8, loc="upper right", title="mode (lowest speed)", title_fontsize=8)
ax_g.set_title(f"Campbell diagram of the relative equilibrium: v_c = {v_c:.4f}", loc="left")
fig.savefig(out / "02_campbell.png", dpi=110)
print(f"figure: {out / '02_campbell.png'}")
