"""05 - A parameter study on Dask: the down sweep (Fig. 8's amplitude against v) for three values
of the preload delta, its points run as tasks on a local Dask cluster.

Starts a two-worker local cluster (the same code runs on a remote one: pass its scheduler's
address as ``scheduler="tcp://HOST:8786"``), sweeps v from 1.6 down to 0.8 for each delta,
prints where stick-slip sets in and the linear critical speed of each, and draws the amplitude of
x1 against v.

    python docs/examples/05_parameter_study_on_dask.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from distributed import Client, LocalCluster

import stickslip as ss

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "figures" / "examples"
out.mkdir(parents=True, exist_ok=True)

deltas = (12.0, 14.59, 17.0)  # 14.59 is the calibrated default (docs/model.md)
speeds = np.linspace(1.6, 0.8, 9)
if __name__ == "__main__":  # Dask's worker processes import this file: start the cluster only here
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        result = ss.sweep(ss.Params(), speeds, "down", param="delta", values=deltas,
                          t_transient=30.0, t_record=10.0, executor="dask", client=client)  # fmt: skip
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for k, delta in enumerate(deltas):
        pts = result.for_direction("down", delta)
        onset = result.max_stick_slip_speed("down", delta)
        v_c = result.linear_critical[delta]
        print(f"delta = {delta:g}: linear critical speed {v_c:.4f}, stick-slip up to v = {onset}")
        ax.plot([p.v for p in pts], [p.amplitude for p in pts], "o-", color=f"C{k}", label=f"δ = {delta:g}")
        ax.axvline(v_c, color=f"C{k}", ls=":", lw=1)
    ax.set_xlabel("disc speed v (dimensionless; dotted: each δ's linear critical speed)")
    ax.set_ylabel("amplitude of x1 (half peak to peak)")
    ax.legend(title="preload", fontsize=8)
    ax.set_title(f"Down sweeps on Dask: {len(result.points)} points in {result.wall_s:.1f} s", loc="left")
    fig.savefig(out / "05_dask_study.png", dpi=110)
    print(f"figure: {out / '05_dask_study.png'}")
