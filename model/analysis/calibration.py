"""The two parameters the paper does not give, fitted to the numbers it prints (docs/model.md).

* ``k``, the stiffness of each of the p boundary springs (Sec. 2.1, Fig. 4: "k depends on
  the material properties", no value): the paper's disc vibrates at its first-order
  frequency 1.25 Hz at v = 1 and at v = 2. `fit_k` is the least-squares k over those two
  speeds of the reduced disc mode (`stability.disc_mode`, contact frozen at sigma = 0, where
  the contact springs' weight phi(sigma)^2 = 1/2 is its mean over sigma). In the material
  frame the mode does not depend on v except through mu(v) in the friction term, so one k
  fits both speeds.
* ``delta``, the preload Lambda/h (never given): `fit_delta` minimises the sum of squares of
  the three printed numbers it controls, each residual in units of the printed precision
  (half the last printed digit, 0.005): the x-mode real parts 0.22 at v = 1 and -0.27 at
  v = 2 (Sec. 2.2) and the critical speed 1.25 (Fig. 8). Delta enters through |P| =
  K_y K_en Delta / (K_y + K_en), the normal force that scales the friction slope.

The two fits barely interact (k moves the pads' eigenvalues by < 1e-6), so each is done at
the other's current value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from stickslip.model.analysis import stability
from stickslip.model.description.params import Params

#: The paper's printed numbers that the fits use, and the speeds they belong to.
DISC_HZ = 1.25  # "1.25 Hz (the first order) ... for transverse motion of the disk" (Sec. 2.1)
DISC_SPEEDS = (1.0, 2.0)  # the two speeds of Figs. 5, 6
PRINTED = {"eig1_re": 0.22, "eig2_re": -0.27, "v_crit": 1.25}  # Sec. 2.2, Fig. 8
PRECISION = 0.005  # half the last printed digit of each


@dataclass(frozen=True)
class Fit:
    """One fitted parameter: its value, the objective there, and what it reproduces."""

    key: str
    value: float
    objective: float  # sum of squared scaled residuals
    computed: dict[str, float]  # name -> the model's number at ``value``
    residuals: dict[str, float]  # name -> (computed - printed) / PRECISION


def disc_hz(params: Params, v: float) -> float:
    """The reduced disc mode's frequency (Hz, cycles per unit t) at speed v, contact at sigma = 0."""
    return stability.disc_mode(stability.analyse(params, v)).imag / (2.0 * math.pi)


def printed_numbers(params: Params) -> dict[str, float]:
    """The model's values of the three numbers `fit_delta` fits (names as in `PRINTED`)."""
    z1 = stability.x_mode(params, stability.analyse(params, 1.0).eigenvalues)
    z2 = stability.x_mode(params, stability.analyse(params, 2.0).eigenvalues)
    v_c = stability.critical_speed(params)
    return {"eig1_re": z1.real, "eig2_re": z2.real, "v_crit": math.nan if v_c is None else v_c}


def _scaled(computed: dict[str, float], printed: dict[str, float]) -> dict[str, float]:
    return {name: (computed[name] - printed[name]) / PRECISION for name in printed}


def fit_k(params: Params, lo: float = 1e6, hi: float = 1e8) -> Fit:
    """The boundary stiffness k that puts the reduced disc mode at 1.25 Hz at v = 1 and v = 2
    (least squares over `DISC_SPEEDS`, residuals in units of `PRECISION`)."""

    def computed(k: float) -> dict[str, float]:
        prm = params.with_(k=k)
        return {f"disc_v{v:g}": disc_hz(prm, v) for v in DISC_SPEEDS}

    printed = {f"disc_v{v:g}": DISC_HZ for v in DISC_SPEEDS}

    def objective(log_k: float) -> float:
        return float(sum(r * r for r in _scaled(computed(math.exp(log_k)), printed).values()))

    res = optimize.minimize_scalar(objective, bounds=(math.log(lo), math.log(hi)), method="bounded",
                                   options={"xatol": 1e-7})  # fmt: skip
    k = float(math.exp(res.x))
    got = computed(k)
    return Fit("k", k, objective(res.x), got, _scaled(got, printed))


def fit_delta(params: Params, lo: float = 10.0, hi: float = 20.0) -> Fit:
    """The preload Delta that best reproduces 0.22, -0.27 and v_c = 1.25 (least squares of the
    residuals in units of the printed precision `PRECISION`)."""

    def objective(delta: float) -> float:
        r = _scaled(printed_numbers(params.with_(delta=delta)), PRINTED)
        return float(sum(x * x for x in r.values()))

    res = optimize.minimize_scalar(objective, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    delta = float(res.x)
    got = printed_numbers(params.with_(delta=delta))
    return Fit("delta", delta, objective(delta), got, _scaled(got, PRINTED))


def calibrate(params: Params, rounds: int = 2) -> tuple[Fit, Fit]:
    """Both fits, alternated ``rounds`` times from ``params`` (they converge in one)."""
    prm = params
    fk = fd = None
    for _ in range(rounds):
        fd = fit_delta(prm)
        prm = prm.with_(delta=fd.value)
        fk = fit_k(prm)
        prm = prm.with_(k=fk.value)
    assert fk is not None and fd is not None
    return fk, fd


def round_sig(x: float, digits: int) -> float:
    """x rounded to ``digits`` significant figures (how the defaults in SPECS are written)."""
    return float(np.format_float_positional(x, precision=digits, unique=False, fractional=False))


__all__ = [
    "DISC_HZ", "DISC_SPEEDS", "PRECISION", "PRINTED", "Fit", "calibrate", "disc_hz", "fit_delta", "fit_k",
    "printed_numbers", "round_sig",
]  # fmt: skip
