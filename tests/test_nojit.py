"""``NUMBA_DISABLE_JIT=1`` runs the whole package as plain Python (numba's debugging switch), with the
numbers of the compiled kernels: a short reduced run, a short FD run and a tiny ensemble sweep
(narrow lanes and a vector block), in a subprocess with JIT off, against the same runs compiled.

The compiled kernels contract a * b + c into fused multiply-adds (`model.jit.FAST`), Python does
not, so the two agree to rounding, not bit for bit. Pure Python is ~1000x slower: the runs are
a few hundred steps. Run this file as a script (``python tests/test_nojit.py OUT.npz``) to write
the runs' numbers.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

N_TRANSIENT, N_RECORD = 40, 60  # ensemble steps: the statistics see both halves of the window


def runs() -> dict[str, np.ndarray]:
    """The numbers compared: each run's final state and trace, and the lanes' statistics."""
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.lanes import run_lanes
    from stickslip.model.integration.simulate import simulate
    from stickslip.model.systems.reduced import pack
    from stickslip.model.systems.states import initial_state

    out: dict[str, np.ndarray] = {}
    red = simulate(Params({"v": 1.0, "t_end": 0.05}), sample_every=50)
    out["reduced_state"], out["reduced_trace"] = red.final_state, red.trace
    fd = simulate(Params({"v": 1.0, "model": "fd", "p": 8, "t_end": 0.002}), sample_every=5)
    out["fd_state"], out["fd_trace"] = fd.final_state, fd.trace
    cases = [
        Params({"v": 1.0}),  # stick law, Tustin exponent: the fast variant
        Params({"v": 1.0, "friction": "tanh"}),  # the general variant
        Params({"v": 1.4, "stribeck_exp": 1.5, "init": "equilibrium", "perturb": 1e-3}),
    ]
    st, pa = np.array([initial_state(q) for q in cases]), np.array([pack(q) for q in cases])
    dt = cases[0].dt
    every = slice(None)
    for name, narrow, sel in (("narrow", True, every), ("fast", False, [0]), ("vec", False, every)):
        run = run_lanes(st[sel], pa[sel], dt, N_TRANSIENT, N_RECORD, narrow=narrow)
        out[f"{name}_state"] = run.final_state
        out[f"{name}_stats"] = np.array(
            [[s.amplitude, s.stick_fraction, s.growth_rate, s.x_min, s.x_max] for s in run.summaries]
        )
        out[f"{name}_fig8"] = np.concatenate(run.fig8 + run.fig8_t)
    return out


@pytest.fixture(scope="module")
def jit_off(tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    path = tmp_path_factory.mktemp("nojit") / "runs.npz"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, __file__, str(path)], env=env, check=True, timeout=600)
    with np.load(path) as data:
        return dict(data)


@pytest.fixture(scope="module")
def jit_on() -> dict[str, np.ndarray]:
    return runs()


@pytest.mark.parametrize("name", ["reduced", "fd", "narrow", "fast", "vec"])
def test_jit_off_gives_the_compiled_numbers(jit_off, jit_on, name: str) -> None:
    keys = [k for k in jit_on if k.startswith(name + "_")]
    assert keys
    for key in keys:
        got, want = jit_off[key], jit_on[key]
        assert got.shape == want.shape, key
        scale = float(np.max(np.abs(want), initial=0.0, where=np.isfinite(want)))
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-11 * scale, equal_nan=True, err_msg=key)


def test_the_runs_did_something(jit_on) -> None:
    """The compared runs moved and the ensemble recorded (the comparison is not of zeros)."""
    assert np.all(np.isfinite(jit_on["vec_stats"][:, [0, 3, 4]]))
    assert np.all(jit_on["vec_stats"][:, 0] > 0.0)
    assert jit_on["reduced_trace"].shape[0] >= 10
    assert np.any(jit_on["fd_state"] != 0.0)


if __name__ == "__main__":
    np.savez(Path(sys.argv[1]), **runs())
