"""The pads' mirror symmetry S of the 14-state, and the split into symmetric and antisymmetric parts.

The mirror swaps the pads (`layout.PadAxis`): x_u <-> x_l and phi_u <-> phi_l keep their sign (the
disc drags both pads the same way and the friction moment tilts both alike), y_u <-> -y_l (the pads
sit on opposite sides of the disc) and the disc's M -> -M; the velocities follow their positions.
S is a signed permutation, S^2 = 1. Fix(S) (the synchronous motions: x_u = x_l, y_u = -y_l,
phi_u = phi_l, M = 0) is 6-dimensional, its complement Fix(-S) (the pads' relative motion and the
disc) 8-dimensional; `bases` gives orthonormal bases of both.

Eqs. (4a-f) as printed are not exactly equivariant: the tilt terms eta6 P sin(phi) of (4a, d) and
K_t2 (x / eta6 - |F| / K_t1) sgn sin(phi) of (4b, e) carry P (which changes sign with the pad) and
phi (which does not) together. `equivariance_defect` measures |f(Sx) - S f(x)| against |f(x)| per
entry; docs/continuation.md gives the numbers and what the continuation makes of them.
"""

from __future__ import annotations

import numpy as np

from stickslip.model.systems.layout import IM, IPHI, IX, IY, N_DOF, N_PAD, N_STATE

#: The mirror's sign on each pad coordinate (its offset in the state) and on the disc.
PAD_SIGNS = {IX: 1.0, IY: -1.0, IPHI: 1.0}
DISC_SIGN = -1.0


def mirror() -> np.ndarray:
    """S: the 14 x 14 signed permutation that exchanges the pads (module docstring)."""
    s = np.zeros((N_STATE, N_STATE))
    for velocity in (0, N_DOF):
        for off, sign in PAD_SIGNS.items():
            u, lo = velocity + off, velocity + off + N_PAD - 1
            s[u, lo] = s[lo, u] = sign
        s[velocity + IM, velocity + IM] = DISC_SIGN
    return s


def bases() -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases (columns) of Fix(S) and Fix(-S), in state order: (e_u +- sign e_l) / sqrt 2
    for each pad coordinate, e_M in Fix(-S). The first half of each basis is positions."""
    sym: list[np.ndarray] = []
    anti: list[np.ndarray] = []
    r = 1.0 / np.sqrt(2.0)
    for velocity in (0, N_DOF):
        for off, sign in PAD_SIGNS.items():
            e = np.zeros(N_STATE)
            e[velocity + off] = r
            sym.append(e.copy())
            anti.append(e.copy())
            sym[-1][velocity + off + 1] = sign * r
            anti[-1][velocity + off + 1] = -sign * r
        e = np.zeros(N_STATE)
        e[velocity + IM] = 1.0
        (sym if DISC_SIGN > 0.0 else anti).append(e)
    return np.array(sym).T, np.array(anti).T


def from_upper(states: np.ndarray) -> np.ndarray:
    """The synchronous states that follow the upper pad: the lower pad set to the mirror image of the
    upper, M = 0 (rows of ``states``, or one state). Unlike the projection E E^T, which averages
    the pads, this keeps the upper pad's cycle when the two have drifted apart in phase."""
    out = np.array(states, dtype=float, copy=True)
    for velocity in (0, N_DOF):
        for off, sign in PAD_SIGNS.items():
            out[..., velocity + off + 1] = sign * out[..., velocity + off]
        out[..., velocity + IM] = 0.0
    return out


def equivariance_defect(field, states: np.ndarray, s: np.ndarray | None = None) -> np.ndarray:  # type: ignore[no-untyped-def]
    """max over ``states`` of |f(S x) - S f(x)|, per state entry, over max |f(x)| there."""
    s = mirror() if s is None else s
    err = np.zeros(N_STATE)
    size = np.zeros(N_STATE)
    for x in np.atleast_2d(states):
        fx = field(x)
        err = np.maximum(err, np.abs(field(s @ x) - s @ fx))
        size = np.maximum(size, np.abs(fx))
    return err / np.where(size > 0.0, size, 1.0)


def split(monodromy: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The monodromy's blocks on Fix(S) and Fix(-S) (each in its `bases`) and the size of the
    coupling between them, |off-diagonal blocks| / |M| (Frobenius; 0 for an equivariant flow at a
    symmetric orbit, where M commutes with S)."""
    e_s, e_a = bases()
    q = np.hstack([e_s, e_a])
    m = q.T @ monodromy @ q
    k = e_s.shape[1]
    off = np.sqrt(np.sum(m[:k, k:] ** 2) + np.sum(m[k:, :k] ** 2))
    return m[:k, :k], m[k:, k:], float(off / np.linalg.norm(m))


__all__ = ["DISC_SIGN", "PAD_SIGNS", "bases", "equivariance_defect", "from_upper", "mirror", "split"]
