"""04 - Record, then check: a run written to a Rerun recording, and the recording judged from its
own scalars, as CI does (`stickslip check FILE --expect stick-slip`).

Records the v = 1 case and the v = 2 case (steady sliding after a decaying transient), checks
both files, prints the verdicts, and draws the recorded x1 of each with its verdict. Open a
recording in the Rerun viewer with `rerun FILE.rrd`.

    python docs/examples/04_record_then_check.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import stickslip as ss

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "figures" / "examples"
out.mkdir(parents=True, exist_ok=True)
recordings = Path(__file__).parents[2] / "recordings" / "examples" if len(sys.argv) <= 1 else out

fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5), constrained_layout=True)
for ax, v in zip(axes, (1.0, 2.0), strict=True):
    path = recordings / f"v{v:g}.rrd"
    run = ss.record(path, ss.Params(v=v), t_end=20.0)
    report = ss.check(path)  # read back from the file alone
    hz = report["dominant_hz"]
    dominant = "none" if hz is None else f"{hz:.3f} cycles/unit"
    print(f"{path.name}: {report['status']}, complete {report['complete']}, regime {report['regime']}, "
          f"dominant {dominant}, {path.stat().st_size / 1e6:.2f} MB")  # fmt: skip
    ax.plot(run["t"], run["x1"], lw=0.7)
    ax.set_ylabel("x1")
    ax.set_title(f"v = {v:g}: check says {report['regime']} ({report['detail']})", loc="left", fontsize=9)
axes[-1].set_xlabel("t (dimensionless time units)")
fig.savefig(out / "04_record_check.png", dpi=110)
print(f"figure: {out / '04_record_check.png'}")
