"""Helpers shared by several test modules (test modules import from here, tests/browser.py or
conftest.py, never from each other)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from stickslip.model.analysis.regime import stick_intervals
from stickslip.model.cycles.continuation.diagram import Branch, CyclePoint, Diagram
from tests.conftest import cached_run


# --- waiting ----------------------------------------------------------------------------------
def wait_for(pred, timeout: float = 30.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError("condition not reached")


def jit_off_and_on(code: str) -> tuple[np.ndarray, np.ndarray]:
    """Run ``code`` (which saves an array to ``sys.argv[1]``) in a fresh Python with
    NUMBA_DISABLE_JIT=1 and then =0: (the pure-Python array, the compiled one)."""
    outs = []
    for jit_off in ("1", "0"):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "out.npy"
            env = {**os.environ, "NUMBA_DISABLE_JIT": jit_off}
            subprocess.run([sys.executable, "-c", code, str(path)], env=env, check=True, timeout=600)
            outs.append(np.load(path))
    return outs[0], outs[1]


@contextmanager
def mounted(target: Path, *args: str) -> Iterator[Path]:
    """``mount ARGS target`` (made if missing); skips where mounting is not permitted; unmounted after."""
    target.mkdir(exist_ok=True)
    r = subprocess.run(["mount", *args, str(target)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"mounting is not permitted here ({r.stderr.strip()})")
    try:
        yield target
    finally:
        subprocess.run(["umount", "-l", str(target)], capture_output=True)


@contextmanager
def small_disk(tmp_path: Path, size: str = "1m") -> Iterator[Path]:
    """A tmpfs of ``size`` mounted under tmp_path (a disk that fills for real); skips where mounting
    is not permitted; unmounted after."""
    with mounted(tmp_path / "disk", "-t", "tmpfs", "-o", f"size={size}", "tmpfs") as disk:
        yield disk


# --- a hand-built bifurcation diagram (the continuation's outputs without a continuation) -------
HOPF, FOLD, GRAZING = 1.25, 2.2, 1.4


def cycle_point(v: float, amplitude: float, stable: bool) -> CyclePoint:
    mu_out = 0.8 if stable else 1.3
    return CyclePoint(
        v=v, period=1 / 3.1, x1_min=0.011 - amplitude, x1_max=0.011 + amplitude,
        stick_fraction=0.0 if v < GRAZING and not stable else 0.05,
        multipliers_sym=np.array([1.0 + 0j, mu_out + 0j, 0.1 + 0.2j]),
        multipliers_anti=np.array([0.9994 + 0j, 0.05 + 0j]),
        residual=1e-10, state=np.zeros(14),
    )  # fmt: skip


def hand_built_diagram(law: str = "tanh", shift: float = 0.0) -> Diagram:
    """Test data for the outputs: an unstable branch from the Hopf point up to the fold, a stable one
    from the fold down to v = 0.6 (amplitudes made up in the shape a subcritical Hopf has)."""
    up = tuple(
        cycle_point(v, 0.05 * math.sqrt((v - HOPF) / (FOLD - HOPF)), False)
        for v in np.linspace(HOPF, FOLD, 8)
    )
    down = tuple(cycle_point(v, 0.05 + 0.02 * (FOLD - v), True) for v in np.linspace(FOLD, 0.6, 9))
    return Diagram(
        HOPF, GRAZING, FOLD + shift, (Branch(False, up, law, "hopf"), Branch(True, down, law, "hopf"))
    )


# --- braking from v0 = 2 (Fig. 10) ----------------------------------------------------------------
def braking_run(decel: float):
    """Fig. 10: braking from v0 = 2 at a-bar = decel, 50 time units past standstill."""
    return cached_run(2.0, t_end=2.0 / -decel + 50.0, sample_every=20, decel=decel)


def stick_slip_phase(decel: float) -> tuple[float, float, float, float]:
    """(first stick time, the start of the stick that holds the pad for good, largest half
    peak-to-peak of x_u in between, the longest time between two stick onsets in between): all
    measured on the upper pad, none assumed from the kinematics."""
    r = braking_run(decel)
    iv = stick_intervals(r["t"], r["stick_u"])
    t_first, t_held = iv[0][0], iv[-1][0]
    m = (r["t"] >= t_first) & (r["t"] <= t_held)
    gap = float(np.diff([a for a, _ in iv]).max())
    return t_first, t_held, 0.5 * float(np.ptp(r["x_u"][m])), gap


def amplitude_at_speed(decel: float, v: float, width: float = 0.01) -> float:
    """Half peak-to-peak of x_u while the braking disc's speed is within ``width`` of v."""
    r = braking_run(decel)
    return 0.5 * float(np.ptp(r["x_u"][np.abs(r["v"] - v) < width]))
