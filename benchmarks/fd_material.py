"""The FD disc in the material frame (the default) at the fitted k: docs/fd.md, "Findings in the
material frame". Prints the table's rates (amplitude: half the beam energy's log-slope) and draws
docs/figures/fd_material_growth.png (ring-mode energies against t, v = 1 and v = 2, with and
without the friction-slope term and the contact springs). About a minute:

    .venv/bin/python benchmarks/fd_material.py [--no-figure]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from stickslip.model.analysis import modal
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import BlowUp, Simulator
from stickslip.model.systems.build import build
from stickslip.model.systems.fd import B_FRIC, B_LOAD, W0, from_reduced, variant
from stickslip.model.systems.layout import CH
from stickslip.model.systems.states import initial_state

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"
P0 = 50


def run(v: float, friction_term: bool = True, springs: bool = True, t_end: float = 100.0, p: int = P0,
        contact: str = "point", seed: bool = False, **kw: float):  # fmt: skip
    """(rows, t, W, W', params, stop message) of a coupled FD run from the preload; W seeded at 1e-6
    when asked or when the contact springs are off (nothing else excites W then)."""
    prm = Params({"v": v, "p": p, "k": Params().k * P0 / p, **kw})
    system = build(variant(prm, contact=contact))
    state = None
    if seed or not springs:
        state = from_reduced(initial_state(prm), system.x_nodes, prm.l)
        state[W0 : W0 + p] += 1e-6 * np.random.default_rng(0).standard_normal(p)
    sim = Simulator(system, state=state, sample_every=10)
    sim.par[B_FRIC] = sim.par[B_FRIC] if friction_term else 0.0
    sim.par[B_LOAD] = sim.par[B_LOAD] if springs else 0.0
    rows, w, wd, stop = [], [], [], None
    for _ in range(round(t_end / prm.dt) // 10_000):
        try:
            ch = sim.advance(10_000)
        except BlowUp as exc:
            stop = str(exc).split(":")[0]
            break
        rows.append(ch.rows)
        w.append(ch.fields["w"][9::10])
        wd.append(ch.fields["wd"][9::10])
    r = np.concatenate(rows)
    return r, r[9::10, 0], np.concatenate(w), np.concatenate(wd), sim.params, stop


def rate(t: np.ndarray, w: np.ndarray, wd: np.ndarray, prm: Params, a: float, b: float) -> tuple[float, int]:
    """(amplitude growth rate, dominant ring mode) over [a, b)."""
    m = (t >= a) & (t < b)
    rep = modal.modal_report(t[m], w[m], wd[m], np.arange(prm.p) * prm.l / prm.p, prm)
    return rep.energy_growth_rate / 2.0, rep.dominant_mode


CASES = {  # name -> (run keywords, windows)
    "full": ({}, {1.0: (50.0, 100.0), 2.0: (2.0, 10.0)}),
    "without the friction-slope term": ({"friction_term": False, "seed": True},
                                        {1.0: (50.0, 100.0), 2.0: (2.0, 10.0)}),
    "without the contact springs": ({"springs": False}, {1.0: (50.0, 100.0), 2.0: (50.0, 100.0)}),
    "neither": ({"friction_term": False, "springs": False}, {1.0: (50.0, 100.0), 2.0: (50.0, 100.0)}),
}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-figure", action="store_true")
    args = ap.parse_args()
    runs = {}
    print("amplitude growth rate (per unit t), dominant mode; material frame, p = 50, point contact")
    for name, (kw, windows) in CASES.items():
        for v, (a, b) in windows.items():
            _, t, w, wd, prm, stop = run(v, **kw)  # type: ignore[arg-type]
            runs[(name, v)] = (t, w, wd, prm)
            g, n = rate(t, w, wd, prm, a, b)
            print(
                f"  v = {v:g}, {name:32s} [{a:g}, {b:g}]: {g:+.3f} in n = {n}"
                + (f"  ({stop})" if stop else "")
            )
    detune = "without the friction-slope term [2, 10]"
    for v in (1.8, 2.2):
        _, t, w, wd, prm, _ = run(v, friction_term=False, seed=True, t_end=10.0)
        print(f"  detuned: v = {v:g}, {detune}: {rate(t, w, wd, prm, 2.0, 10.0)[0]:+.3f}")
    _, t, w, wd, prm, _ = run(2.0, friction_term=False, seed=True, t_end=10.0, k_y=9e7)
    print(f"  detuned: v = 2, K_y x 3, {detune}: {rate(t, w, wd, prm, 2.0, 10.0)[0]:+.3f}")
    rows = run(1.0)[0]
    s = summarize(rows[:, CH["t"]], rows[:, CH["x_u"]], rows[:, CH["stick_u"]], t_start=50.0)
    print(f"  pads at v = 1 over [50, 100]: {s.dominant_hz:.4f} Hz, amplitude {s.amplitude:.5f}, "
          f"stick {s.stick_fraction:.4f}")  # fmt: skip
    if not args.no_figure:
        figure(runs)


def figure(runs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 4, figsize=(16, 7), sharex="col")
    for j, name in enumerate(CASES):
        for i, v in enumerate((1.0, 2.0)):
            t, w, wd, prm = runs[(name, v)]
            e = modal.modal_energy(w, wd, prm)
            a = ax[i, j]
            for n in range(1, 8):
                a.semilogy(t, e[:, n] + 1e-300, lw=0.9, label=f"n = {n}")
            a.set(title=f"v = {v:g}, {name}", xlabel="t", ylabel="mode energy" if j == 0 else None)
            a.set_ylim(1e-16, None)
    ax[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle("FD disc, material frame, k = 1.58e7, p = 50: ring-mode energies (docs/fd.md)")
    fig.tight_layout()
    fig.savefig(OUT / "fd_material_growth.png", dpi=100)
    plt.close(fig)
    print(f"  figure: {OUT / 'fd_material_growth.png'}")


if __name__ == "__main__":
    main()
