"""01 - Simulate and plot: the paper's stick-slip case (v = 1, Fig. 6).

Runs the 7-DOF model for 30 time units from the default start, prints the regime, the dominant
frequency in both unit systems and the amplitude, and draws x1 over the whole run, then the last
five cycles in milliseconds: both pads' x and the upper pad's relative velocity with its stick phases.

    python docs/examples/01_simulate_and_plot.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import stickslip as ss

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "figures" / "examples"
out.mkdir(parents=True, exist_ok=True)

params = ss.Params(v=1.0)  # keyword construction; everything else is Table 1's default
r = ss.simulate(params, t_end=30.0)
units = ss.Units.of(params)
s = ss.summarize(r["t"], r["x1"], r["stick1"])  # the last half of the run
print(f"regime: {s.regime}")
print(f"dominant frequency: {s.dominant_hz:.3f} cycles/unit = {units.hz(s.dominant_hz) / 1e3:.2f} kHz")
print(
    f"amplitude of x1: {s.amplitude:.4f} = {units.x_mm(s.amplitude):.1f} mm; "
    f"stuck {100 * s.stick_fraction:.0f} % of the time"
)

fig, (ax_all, ax_x, ax_v) = plt.subplots(3, 1, figsize=(8, 7), constrained_layout=True,
                                         gridspec_kw={"height_ratios": [1, 1.4, 1.4]})  # fmt: skip
ax_all.plot(r["t"], r["x1"], lw=0.6)
ax_all.set_ylabel("x1")
ax_all.set_xlabel("t (dimensionless time units): the oscillation grows into stick-slip")
zoom = r["t"] >= r["t"][-1] - 1.5  # the last 1.5 units: about five cycles
t_ms = units.seconds(r["t"][zoom]) * 1e3
ax_x.plot(t_ms, r.pads.upper.x[zoom], label="x1 (upper pad)")
ax_x.plot(t_ms, r.pads.lower.x[zoom], "--", label="x2 (lower pad)")
ax_x.set_ylabel("x (dimensionless)")
ax_x.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
ax_v.plot(t_ms, r["vr1"][zoom], color="C2", label="v_r1")
ax_v.fill_between(t_ms, 0, 1, where=r["stick1"][zoom] > 0.5, transform=ax_v.get_xaxis_transform(),
                  color="orange", alpha=0.3, label="upper pad stuck")  # fmt: skip
ax_v.set_ylabel("relative velocity v_r1")
ax_v.set_xlabel("t (ms; 1 time unit = %.3f ms)" % (units.second_per_unit * 1e3))
ax_v.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
fig.suptitle(f"v = 1: {s.regime} at {units.hz(s.dominant_hz) / 1e3:.2f} kHz, amplitude {s.amplitude:.4f}")
fig.savefig(out / "01_simulate.png", dpi=110)
print(f"figure: {out / '01_simulate.png'}")
