"""Figures and numbers of docs/fd.md: the FD disc of Section 2.1 against the reduced model.

Run:  .venv/bin/python benchmarks/fd_figures.py            (about 6 minutes on one core)
      .venv/bin/python benchmarks/fd_figures.py --growth   (only fd_growth_vs_p.png, ~5 min)

Writes docs/figures/fd_*.png and prints every number that docs/fd.md quotes.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stickslip.model.analysis import modal  # noqa: E402
from stickslip.model.analysis.regime import spectrum, summarize  # noqa: E402
from stickslip.model.description.params import Params  # noqa: E402
from stickslip.model.integration.simulate import Simulator, simulate  # noqa: E402
from stickslip.model.systems import reduced  # noqa: E402
from stickslip.model.systems.build import build  # noqa: E402
from stickslip.model.systems.fd import B_FRIC, W0, fd_pack, from_reduced, rhs_array, trial_shape, variant  # noqa: E402
from stickslip.model.systems.layout import CH  # noqa: E402

OUT = ROOT / "docs" / "figures"
K0, P0 = Params().k, 50


def refined(p: int, **kw: float | str) -> Params:
    return Params({"p": p, "k": K0 * P0 / p, **kw})


def fd_run(
    prm: Params,
    t_end: float,
    frame: str = "paper",
    friction_term: bool = True,
    load_alone: bool = False,
    contact: str = "point",
):
    """Rows (every 10 steps) and W, W' fields (every 100 steps) of an FD run."""
    f0 = prm.groups.eta5 * prm.k_en * prm.y_static
    system = build(
        variant(prm, frame, contact=contact), coupled=not load_alone, load=f0 if load_alone else 0.0
    )
    sim = Simulator(system, sample_every=10)
    if not friction_term:
        sim.par[B_FRIC] = 0.0
    rows, w, wd = [], [], []
    for _ in range(round(t_end / prm.dt) // 100_000):
        ch = sim.advance(100_000)
        rows.append(ch.rows)
        w.append(ch.fields["w"][9::10])
        wd.append(ch.fields["wd"][9::10])
    rows = np.concatenate(rows)
    return rows, rows[9::10, 0], np.concatenate(w), np.concatenate(wd), sim


def pads(rows: np.ndarray, t_start: float):
    return summarize(rows[:, CH["t"]], rows[:, CH["x_u"]], rows[:, CH["stick_u"]], t_start=t_start)


def projection_errors(ps: tuple[int, ...]) -> list[float]:
    s14 = np.array([0.03, 0.028, -7.2, 7.3, 1e-3, 1.1e-3, 0.5, 0.2, 0.21, 0.1, -0.1, 0.01, 0.02, 0.3])
    errs = []
    for p in ps:
        prm = refined(p, v=1.0)
        ds14, aux = np.zeros(14), np.zeros(13)
        reduced.rhs(0.337, s14, reduced.pack(prm), ds14, aux)
        x = np.arange(p) * prm.l / p
        s = from_reduced(s14, x, prm.l)
        ds = np.zeros_like(s)
        ds[:] = rhs_array(0.337, s, fd_pack(prm))
        mdd = (2.0 / p) * trial_shape(x, prm.l) @ ds[W0 + p :]
        errs.append(abs(mdd - ds14[13]) / abs(ds14[13]))
    return errs


def fig_convergence(pads_hz: dict[int, float]) -> None:
    ps = (25, 50, 100, 200, 400)
    dx = np.array([1.0 / p for p in ps])
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    print("\n## spatial convergence")
    for n in (1, 2, 3):
        exact = np.array(modal.continuum_frequencies(variant(Params(), "paper"), 1.0, n))
        err = [
            np.max(np.abs(np.array(modal.grid_frequencies(variant(refined(p), "paper"), 1.0, n)) - exact))
            for p in ps
        ]
        ax[0].loglog(dx, err, "o-", label=f"beam mode n = {n} (paper frame, v = 1)")
        print(f"beam n={n}: |f_grid - f_exact| at p={ps}: " + ", ".join(f"{e:.3e}" for e in err))
        print(
            "   observed orders: "
            + ", ".join(f"{math.log2(err[i] / err[i + 1]):.3f}" for i in range(len(ps) - 1))
        )
    perr = projection_errors(ps)
    ax[0].loglog(dx, perr, "s--", label="Eq. (9) vs projected FD beam (relative)")
    print(
        "projection of the FD beam on Eq. (8) vs Eq. (9): rel. error " + ", ".join(f"{e:.2e}" for e in perr)
    )
    ax[0].loglog(dx, 0.5 * perr[1] * (dx / dx[1]) ** 2, "k:", label="slope 2")
    ax[0].set_xlabel("dx / L")
    ax[0].set_ylabel("error")
    ax[0].legend(fontsize=8)
    ax[0].set_title("second order in dx")
    p_list = sorted(pads_hz)
    ax[1].plot(p_list, [pads_hz[p] for p in p_list], "o-")
    ax[1].set_xlabel("p (nodes)")
    ax[1].set_ylabel("pads' limit-cycle frequency at v = 1 (Hz)")
    ax[1].set_title("pads' frequency vs grid (window t in [50, 100])")
    fig.tight_layout()
    fig.savefig(OUT / "fd_convergence.png", dpi=110)
    plt.close(fig)


def fig_pads(rows_fd: np.ndarray, red) -> None:
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    keep = rows_fd[:, 0] >= 90.0
    ax[0].plot(red["t"][red["t"] >= 90], red["x_u"][red["t"] >= 90], label="reduced (Eq. 9)")
    ax[0].plot(rows_fd[keep, 0], rows_fd[keep, CH["x_u"]], "--", label="FD disc, p = 50")
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("x1")
    ax[0].legend(fontsize=8)
    for name, t, x in (("reduced", red["t"], red["x_u"]), ("FD", rows_fd[:, 0], rows_fd[:, CH["x_u"]])):
        f, a = spectrum(t[t >= 50], x[t >= 50])
        ax[1].semilogy(f, a + 1e-12, label=name)
    ax[1].set_xlim(0, 15)
    ax[1].set_xlabel("frequency (Hz)")
    ax[1].set_ylabel("amplitude of x1")
    ax[1].legend(fontsize=8)
    fig.suptitle("v = 1: the pads' stick-slip limit cycle, FD disc vs reduced disc")
    fig.tight_layout()
    fig.savefig(OUT / "fd_pads_v1.png", dpi=110)
    plt.close(fig)


def fig_shares(cases: dict[str, modal.ModalReport]) -> None:
    fig, ax = plt.subplots(figsize=(10, 4))
    n = np.arange(13)
    width = 0.8 / len(cases)
    for i, (label, rep) in enumerate(cases.items()):
        ax.bar(n + (i - len(cases) / 2 + 0.5) * width, rep.shares[:13], width, label=label)
    ax.set_xlabel("ring mode n (n = 1: the mode of Eq. 8)")
    ax.set_ylabel("share of the beam energy")
    ax.set_xticks(n)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("energy share of each mode over the second half of the window")
    fig.tight_layout()
    fig.savefig(OUT / "fd_energy_shares.png", dpi=110)
    plt.close(fig)


def fig_flutter(runs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, Params]], field) -> None:
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for label, (t, w, wd, prm) in runs.items():
        e = modal.modal_energy(w, wd, prm).sum(axis=1)
        ax[0].semilogy(t, e, label=label)
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("beam energy")
    ax[0].legend(fontsize=7)
    ax[0].set_title("coupled FD disc: energy (paper frame)")
    t, w, x = field
    im = ax[1].pcolormesh(x, t, w, shading="auto", cmap="RdBu_r")
    fig.colorbar(im, ax=ax[1], label="W")
    ax[1].set_xlabel("x (disc-fixed)")
    ax[1].set_ylabel("t")
    ax[1].set_title("W(x, t), coupled, v = 2, last time units")
    fig.tight_layout()
    fig.savefig(OUT / "fd_flutter.png", dpi=110)
    plt.close(fig)


def fig_frequencies() -> None:
    vs = np.linspace(0.0, 2.5, 101)
    prm = refined(400)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for n, style in ((1, "-"), (2, "--")):
        pairs = np.array([modal.grid_frequencies(variant(prm, "paper"), v, n) for v in vs])
        ax.plot(vs, pairs[:, 0], "C0" + style, label=f"FD, paper frame, n = {n} (pair)")
        ax.plot(vs, pairs[:, 1], "C0" + style)
        mat = [modal.grid_frequencies(variant(prm, "material"), v, n)[0] for v in vs]
        ax.plot(vs, mat, "C2" + style, label=f"FD, material frame, n = {n}")
    ax.plot(vs, [modal.reduced_frequency(Params(), v) for v in vs], "C3", lw=2, label="Eq. (9), reduced")
    for f in (1.25, 2.5):
        ax.axhline(f, color="k", lw=0.6, ls=":")
    ax.axvline(2.0, color="k", lw=0.6, ls=":")
    ax.set_ylim(0, 6)
    ax.set_xlabel("v")
    ax.set_ylabel("natural frequency (Hz)")
    ax.legend(fontsize=7)
    ax.set_title("disc frequencies, k = 5.7e7 N/m; dotted: the paper's 1.25 and 2.50 Hz")
    fig.tight_layout()
    fig.savefig(OUT / "fd_frequencies.png", dpi=110)
    plt.close(fig)


def frequencies_table() -> None:
    print("\n## natural frequencies (Hz, cycles per unit dimensionless time), p = 50, k = 5.7e7")
    prm = Params()
    for v in (1.0, 2.0):
        red = modal.reduced_frequency(prm, v)
        print(f"v={v:g}: reduced Eq. (9): {red:.3f}")
        for frame in ("paper", "material"):
            modes = modal.natural_frequencies(variant(prm, frame), v)
            for n in (1, 2):
                sel = modes.hz[modes.mode == n]
                gr = modes.growth[modes.mode == n]
                cont = modal.continuum_frequencies(variant(prm, frame), v, n)
                print(
                    f"   {frame:8s} n={n}: FD {', '.join(f'{h:.3f}' for h in sel)} "
                    f"(Re {', '.join(f'{g:+.4f}' for g in gr)}); continuum {cont[0]:.3f}, {cont[1]:.3f}"
                )
        lo, hi = modal.grid_frequencies(variant(prm, "paper"), v, 1)
        print(f"   geometric mean of the paper-frame n=1 pair: {math.sqrt(lo * hi):.3f}")
    g = prm.groups
    k1 = 2 * math.pi / prm.l
    bend = (prm.h / prm.l) ** 2 * k1**4
    target = (2 * math.pi * 1.25) ** 2
    k_material = (target - bend) / (g.eta5 * prm.p / prm.l)
    print(f"k that puts the FD disc's first mode (material frame) at 1.25 Hz: {k_material:.3g} N/m")
    for om in (2 * math.pi * 2.0 * 1.0 * 1 - 2 * math.pi * 1.25, 2 * math.pi * 2.0 + 2 * math.pi * 1.25):
        kk = (om**2 - bend) / (g.eta5 * prm.p / prm.l)
        print(f"   paper frame: |Omega - 2 k1| = 1.25 Hz needs k = {kk:.3g} N/m (Omega = {om:.2f})")


# --- why the coupled disc grows: rate against p, point vs distributed contact --------------
GROWTH_PS = (25, 50, 100, 200, 400)
CASES = (("point", "paper"), ("point", "material"), ("distributed", "paper"), ("distributed", "material"))


def coupled_growth(p: int, v: float, frame: str, contact: str, t_end: float = 150.0):
    """Beam-energy growth rate over [100, 150] of the coupled FD run, its dominant mode and n = 1 share."""
    prm = refined(p, v=v)
    sim = Simulator(build(variant(prm, frame, contact=contact)), sample_every=1000)
    chunks = [sim.advance(100_000) for _ in range(round(t_end / prm.dt) // 100_000)]
    t = np.concatenate([c["t"] for c in chunks])
    k = t >= 100.0
    w = np.concatenate([c.fields["w"] for c in chunks])[k]
    wd = np.concatenate([c.fields["wd"] for c in chunks])[k]
    return modal.modal_report(t[k], w, wd, sim.system.x_nodes, prm)


def frozen_top(p: int, v: float, contact: str) -> tuple[float, int]:
    """Largest Re of a beam eigenvalue of the coupled model, contact frozen (pad-fixed description)."""
    cm = modal.coupled_modes(variant(refined(p, v=v), contact=contact), v, 0.0)
    beam = cm.beam_fraction > 0.9
    i = int(np.argmax(np.where(beam, cm.eigenvalues.real, -np.inf)))
    return float(cm.eigenvalues[i].real), int(cm.mode[i])


def paper_frame_prediction(prm: Params, v: float, f: float, contact: str) -> tuple[float, int]:
    """First-order amplitude growth of the paper-frame run: the follower pair split by the unconvected
    damping (growth +-d) and by the grid's Doppler mismatch v (k - sin(theta)/dx) (frequency +-s)."""
    p, dx, g = int(prm.p), prm.l / int(prm.p), prm.groups
    n = modal.mode_numbers(p)
    k = 2.0 * np.pi * n / prm.l
    om = np.sqrt(modal.stiffness_eigenvalues(prm))
    q = g.eta1 * v * k / (2.0 * om) + 1j * v * (k - np.sin(2.0 * np.pi * n / p) / dx)
    e = modal.follower_rates(variant(prm, contact=contact), f)
    rate = np.abs(np.sqrt(q * q + 2.0 * e * q).real) - 0.5 * g.eta1
    m = 1 + int(np.argmax(rate[1:]))
    return float(rate[m]), m


def fig_growth_vs_p() -> None:
    print("\n## why the coupled disc grows: energy growth rate over [100, 150] against p (k p fixed)")
    sims: dict[tuple[str, str, float], list[float]] = {}
    for contact, frame in CASES:
        for v in (1.0, 2.0):
            rates = []
            for p in GROWTH_PS:
                rep = coupled_growth(p, v, frame, contact)
                rates.append(rep.energy_growth_rate)
                top = np.argsort(rep.shares)[::-1][:2]
                print(
                    f"{contact:11s} {frame:8s} v={v:g} p={p:3d}: energy rate {rep.energy_growth_rate:+.4f} "
                    f"share(n=1) {rep.first_mode_share:.3f} top "
                    + ", ".join(f"n{n} {rep.shares[n]:.2f}" for n in top)
                )
            sims[(contact, frame, v)] = rates
            slope = np.polyfit(np.log(GROWTH_PS[1:]), np.log(np.maximum(rates[1:], 1e-6)), 1)[0]
            print(f"   fitted over p >= 50: rate ~ p^{slope:+.2f}")
    print("\nfrozen contact (modal.coupled_modes, pad-fixed): top beam eigenvalue Re (amplitude), mode")
    frozen: dict[tuple[str, float], list[float]] = {}
    for contact in ("point", "distributed"):
        for v in (1.0, 2.0):
            tops = [frozen_top(p, v, contact) for p in GROWTH_PS]
            frozen[(contact, v)] = [r for r, _ in tops]
            print(
                f"{contact:11s} v={v:g}: "
                + ", ".join(f"p={p} {r:+.4f} (n{n})" for p, (r, n) in zip(GROWTH_PS, tops, strict=True))
            )
    print(
        "\nfirst order in the follower load, f = eta5 eta6 sum F s at the equilibrium (modal.follower_rates)"
    )
    per_mode = {}
    for contact in ("point", "distributed"):
        for v in (1.0, 2.0):
            f = modal.follower_coefficient(variant(Params({"v": v}), contact=contact), v)
            prm = refined(400, v=v)
            e = modal.follower_rates(variant(prm, contact=contact), f)
            half = 0.5 * prm.groups.eta1
            m = 1 + int(np.argmax(e[1:]))
            per_mode[(contact, v)] = e[:16]
            preds = [
                paper_frame_prediction(refined(p, v=v), v, f, contact) for p in (*GROWTH_PS, 1600, 10000)
            ]
            print(
                f"{contact:11s} v={v:g}: f={f:.4f}; material frame e_n - eta1/2: "
                f"max {e[m] - half:+.4f} at n={m} "
                f"(energy {2 * (e[m] - half):+.4f}); n=1: {e[1] - half:+.4f}"
            )
            print(
                "   paper frame (amplitude): "
                + ", ".join(
                    f"p={p} {r:+.3f} (n{n})"
                    for p, (r, n) in zip((*GROWTH_PS, 1600, 10000), preds, strict=True)
                )
            )
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    colors = {"point": "C3", "distributed": "C0"}
    marks = {"paper": "o", "material": "s"}
    for (contact, frame, v), rates in sims.items():
        ax[0].plot(GROWTH_PS, rates, marks[frame] + ("-" if v == 2.0 else "--"), color=colors[contact],
                   label=f"{contact}, {frame}, v={v:g}")  # fmt: skip
    ax[0].axhline(0.0, color="k", lw=0.6)
    ax[0].set_xscale("log")
    ax[0].set_xticks(GROWTH_PS, [str(p) for p in GROWTH_PS])
    ax[0].minorticks_off()
    ax[0].set_xlabel("p (nodes), k p fixed")
    ax[0].set_ylabel("beam energy growth rate over t in [100, 150]")
    ax[0].set_title("coupled runs: bounded, not a power of 1/dx")
    ax[0].legend(fontsize=6, ncol=2)
    for (contact, v), tops in frozen.items():
        ax[1].plot(GROWTH_PS, tops, "o" + ("-" if v == 2.0 else "--"), color=colors[contact],
                   label=f"{contact}, v={v:g}")  # fmt: skip
    ax[1].axhline(0.0, color="k", lw=0.6)
    ax[1].set_xscale("log")
    ax[1].set_xticks(GROWTH_PS, [str(p) for p in GROWTH_PS])
    ax[1].minorticks_off()
    ax[1].set_xlabel("p (nodes)")
    ax[1].set_ylabel("largest Re of a beam eigenvalue (amplitude)")
    ax[1].set_title("contact frozen (pad-fixed): distributed converges")
    ax[1].legend(fontsize=7)
    n = np.arange(16)
    for (contact, v), e in per_mode.items():
        ax[2].plot(
            n[1:], e[1:], ("-" if v == 2.0 else "--"), color=colors[contact], label=f"{contact}, v={v:g}"
        )
    ax[2].axhline(0.5 * Params().groups.eta1, color="k", lw=0.6, ls=":", label="eta1 / 2 (damping)")
    ax[2].set_xlabel("ring mode n")
    ax[2].set_ylabel("f s_n |w_n|^2 / (2 L Omega_n)")
    ax[2].set_title("first-order follower growth per mode (p = 400)")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "fd_growth_vs_p.png", dpi=110)
    plt.close(fig)


def distributed_numbers() -> None:
    """The pads and the energy shares with the contact spread over the pad length b."""
    print("\n## distributed contact (fd_contact = distributed), p = 50, paper frame")
    for v in (1.0, 2.0):
        red = simulate(Params({"v": v}), t_end=100.0, sample_every=10)
        s_red = summarize(red["t"], red["x_u"], red["stick_u"], t_start=50.0)
        rows, t, w, wd, sim = fd_run(Params({"v": v}), 150.0, contact="distributed")
        for a, b in ((50.0, 100.0), (100.0, 150.0)):
            s = pads(rows[(rows[:, 0] >= a) & (rows[:, 0] <= b)], a)
            k = (t >= a) & (t <= b)
            rep = modal.modal_report(t[k], w[k], wd[k], sim.system.x_nodes, sim.params)
            print(
                f"v={v:g} [{a:g}, {b:g}]: {s.regime} f={s.dominant_hz:.4f} amp={s.amplitude:.4g} "
                f"stick={s.stick_fraction:.4f} (reduced [50, 100]: {s_red.regime} f={s_red.dominant_hz:.4f} "
                f"amp={s_red.amplitude:.4g} stick={s_red.stick_fraction:.4f}); share(n=1) "
                f"{rep.first_mode_share:.4f}, dominant n={rep.dominant_mode}, "
                f"energy rate {rep.energy_growth_rate:+.4f}"
            )
    _, t, w, wd, sim = fd_run(Params({"v": 2.0}), 150.0, frame="material", contact="distributed")
    for a, b in ((50.0, 100.0), (100.0, 150.0)):
        k = (t >= a) & (t <= b)
        rep = modal.modal_report(t[k], w[k], wd[k], sim.system.x_nodes, sim.params)
        print(
            f"coupled, distributed, v=2, material [{a:g}, {b:g}]: share(n=1) {rep.first_mode_share:.3f}, "
            f"dominant n={rep.dominant_mode}, energy rate {rep.energy_growth_rate:+.4f}"
        )
    for v in (1.0, 2.0):
        for frame in ("paper", "material"):
            _, t, w, wd, sim = fd_run(
                Params({"v": v}), 60.0, frame=frame, load_alone=True, contact="distributed"
            )
            k = t >= 30.0
            rep = modal.modal_report(t[k], w[k], wd[k], sim.system.x_nodes, sim.params)
            print(
                f"load alone, distributed, v={v:g}, {frame}: share(n=1) {rep.first_mode_share:.3f}, "
                f"dominant n={rep.dominant_mode}, energy rate {rep.energy_growth_rate:+.4f}"
            )


def undamped_paper_frame() -> None:
    """Paper frame, point contact, v = 2, with and without disc damping: the rate as p grows."""
    print("\n## paper frame, point contact, v = 2: energy rate over [100, 150], c = 0 and c = 200")
    for c in (0.0, 200.0):
        for p in (*GROWTH_PS[1:], 800):
            prm = refined(p, v=2.0, c=c, dt=5e-5 if p > 400 else 1e-4)
            sim = Simulator(build(variant(prm)), sample_every=1000)
            chunks = [sim.advance(100_000) for _ in range(round(150.0 / prm.dt) // 100_000)]
            t = np.concatenate([ch["t"] for ch in chunks])
            k = t >= 100.0
            w = np.concatenate([ch.fields["w"] for ch in chunks])[k]
            wd = np.concatenate([ch.fields["wd"] for ch in chunks])[k]
            rep = modal.modal_report(t[k], w, wd, sim.system.x_nodes, prm)
            print(f"c={c:g} p={p}: {rep.energy_growth_rate:+.4f} (n{rep.dominant_mode})")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    if "--growth" in sys.argv:
        fig_growth_vs_p()
        return
    print("# numbers for docs/fd.md (benchmarks/fd_figures.py)")
    frequencies_table()
    fig_frequencies()

    print("\n## pads: FD (paper frame, p = 50) vs reduced, window t in [50, 100]")
    red1 = simulate(Params({"v": 1.0}), t_end=100.0, sample_every=10)
    s_red = summarize(red1["t"], red1["x_u"], red1["stick_u"], t_start=50.0)
    rows1, t1, w1, wd1, sim1 = fd_run(Params({"v": 1.0}), 150.0)
    s_fd = pads(rows1[rows1[:, 0] <= 100.0], 50.0)
    for name, s in (("reduced", s_red), ("FD", s_fd)):
        print(
            f"{name:8s} {s.regime} f={s.dominant_hz:.4f} amp={s.amplitude:.5f} stick={s.stick_fraction:.4f}"
        )
    for key in ("dominant_hz", "amplitude", "stick_fraction"):
        a, b = getattr(s_fd, key), getattr(s_red, key)
        print(f"   {key}: FD/reduced - 1 = {a / b - 1:+.4f}")
    s_late = pads(rows1, 120.0)
    print(f"FD window [120, 150]: {s_late.regime} f={s_late.dominant_hz:.4f} amp={s_late.amplitude:.5f}")
    pads_hz = {50: s_fd.dominant_hz}
    for p in (25, 100):
        rows_p = fd_run(refined(p, v=1.0), 100.0)[0]
        pads_hz[p] = pads(rows_p, 50.0).dominant_hz
    print(
        "pads' frequency at v = 1 vs p: " + ", ".join(f"p={p}: {f:.5f}" for p, f in sorted(pads_hz.items()))
    )
    print(f"   halving dx (p 50 -> 100) changes it by {pads_hz[100] / pads_hz[50] - 1:+.5f}")
    fig_convergence(pads_hz)
    fig_pads(rows1, red1)

    red2 = simulate(Params({"v": 2.0}), t_end=100.0, sample_every=10)
    s_red2 = summarize(red2["t"], red2["x_u"], red2["stick_u"], t_start=50.0)
    rows2, t2, w2, wd2, sim2 = fd_run(Params({"v": 2.0}), 150.0)
    print("\n## v = 2")
    print(f"reduced [50, 100]: {s_red2.regime} amp={s_red2.amplitude:.3g}")
    for a, b in ((20, 40), (50, 100), (100, 150)):
        sel = (rows2[:, 0] >= a) & (rows2[:, 0] <= b)
        s = pads(rows2[sel], a)
        print(
            f"FD [{a}, {b}]: {s.regime} amp={s.amplitude:.3g} f={s.dominant_hz:.3f} stick={s.stick_fraction}"
        )

    print("\n## energy shares (window: second half of the run), first-mode share, Eq. (8) capture, growth")
    cases: dict[str, modal.ModalReport] = {}
    for v in (1.0, 2.0):
        for frame in ("paper", "material"):
            _, t, w, wd, sim = fd_run(Params({"v": v}), 60.0, frame=frame, load_alone=True)
            k = t >= 30.0
            cases[f"load alone, v={v:g}, {frame}"] = modal.modal_report(
                t[k], w[k], wd[k], sim.system.x_nodes, sim.params
            )
    for v, (t, w, wd, sim) in ((1.0, (t1, w1, wd1, sim1)), (2.0, (t2, w2, wd2, sim2))):
        for a, b in ((50.0, 100.0), (100.0, 150.0)):
            k = (t >= a) & (t <= b)
            cases[f"coupled, v={v:g}, paper, t in [{a:g},{b:g}]"] = modal.modal_report(
                t[k], w[k], wd[k], sim.system.x_nodes, sim.params
            )
    for v in (1.0, 2.0):
        _, t, w, wd, sim = fd_run(Params({"v": v}), 150.0, frame="material")
        k = t >= 75.0
        cases[f"coupled, v={v:g}, material"] = modal.modal_report(
            t[k], w[k], wd[k], sim.system.x_nodes, sim.params
        )
    for label, rep in cases.items():
        top = np.argsort(rep.shares)[::-1][:3]
        print(
            f"{label:40s} share(n=1)={rep.first_mode_share:.4f} capture={rep.trial_capture:.4f} "
            f"dominant n={rep.dominant_mode} top3="
            + ", ".join(f"n{n}:{rep.shares[n]:.2f}" for n in top)
            + f" energy growth={rep.energy_growth_rate:+.4f}/t"
        )
    fig_shares({k: v for k, v in cases.items() if ("[100" not in k and "material" not in k) or "load" in k})

    print("\n## flutter: coupled, paper frame, with and without Eq. (5)'s friction-slope load")
    runs = {}
    for v, (t, w, wd, sim) in ((1.0, (t1, w1, wd1, sim1)), (2.0, (t2, w2, wd2, sim2))):
        runs[f"v={v:g}, with eta6 F W_x"] = (t, w, wd, sim.params)
        _, tn, wn, wdn, simn = fd_run(Params({"v": v}), 150.0, friction_term=False)
        runs[f"v={v:g}, without"] = (tn, wn, wdn, simn.params)
    for label, (t, w, wd, prm) in runs.items():
        k = (t >= 60.0) & (t <= 110.0)
        e = modal.modal_energy(w[k], wd[k], prm).sum(axis=1)
        rate = np.polyfit(t[k], np.log(e), 1)[0]
        print(f"{label:22s} energy growth rate over [60, 110]: {rate:+.4f}  (amplitude {rate / 2:+.4f})")
    for v in (1.0, 2.0):
        for frame in ("paper", "material"):
            for sigma in (0.0, 0.01):
                for term in (True, False):
                    cm = modal.coupled_modes(variant(Params({"v": v}), frame), v, sigma, friction_term=term)
                    beam = cm.beam_fraction > 0.9
                    i = np.argmax(np.where(beam, cm.eigenvalues.real, -np.inf))
                    z = cm.eigenvalues[i]
                    pad = cm.eigenvalues[~beam]
                    j = np.argmax(pad.real)
                    print(
                        f"frozen eigen v={v:g} {frame:8s} sigma={sigma:.2f} friction term={term!s:5s}: "
                        f"beam {z.real:+.4f} {abs(z.imag):.3f}i ({abs(z.imag) / 2 / math.pi:.3f} Hz, "
                        f"n={cm.mode[i]}); top pad mode {pad[j].real:+.4f} {abs(pad[j].imag):.3f}i"
                    )
    sel = t2 >= t2[-1] - 3.0
    fig_flutter(runs, (t2[sel], w2[sel], sim2.system.x_nodes))
    distributed_numbers()
    undamped_paper_frame()
    fig_growth_vs_p()


if __name__ == "__main__":
    main()
