"""The adaptive, event-driven integrator of the reduced model and the FD disc: the RK4 Simulator's
counterpart.

`make_advance(pair, key, field)` builds the cached kernel that runs an embedded pair
(`schemes.embedded`) with PI step control from t to t_end on a system's `AdaptiveField`, each pad's
mode of the stick law frozen per step (`integration.modes`), and writes the trace rows (and the
system's fields: the FD disc's W, W') at the given times from the dense output (the same rows,
channels and grid as the RK4 chunk, so recordings, spectra and check see no difference). The
reduced model (`REDUCED`) and the FD disc (`FD`: `modes.fd_stage_rhs`, the modes in its pack's
last two entries, the pads' x' at `modes.FD_XD`; its region adds each pad's contact with the beam
under it) run the tanh and the stick law.

Events. After each accepted step the region of its end state, and of the cubic Hermite midpoint,
are compared with the step's (`modes.region`: mode, band and contact of each pad); under the stick
law also the dense output where a pad's x' peaks inside the step (the cubic Hermite's zero slope),
if the Hermite puts v_r within `BAND_GATE` v_stick of zero there: a visit to the band shorter than
a step, between the probes, is not missed (near the grazing of the band). If one differs, the
switch is bracketed by bisection on the pair's dense output (each probe's region evaluated on the
frozen flow continued past the switch) until the bracket is below `ROOT_TOL` in time; the step is
retaken to the bracket's far end, the modes set to the region found there, and the integration goes
on in the new mode from a fresh first stage. The disc's stop under braking (dv/dt jumps to 0) is a
time event: steps end just before it and go on from it. So no step crosses a switch, and the pair
keeps its order (tests/test_adaptive.py fits it).

`AdaptiveStepper` holds one run's pair, tolerances, step size, modes and counters;
`simulate.AdaptiveSimulator` is the `Simulator` whose `advance` calls it (`run`, the observers, the
chunks and the interrupts are the Simulator's own).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from stickslip.model.analysis.limits import MAX_ABS
from stickslip.model.description.friction import LAW_CODES, STICK
from stickslip.model.description.params import ParamError
from stickslip.model.integration.modes import (
    FD_XD,
    code_mode,
    fd_region,
    fd_stage_rhs,
    fd_stage_row,
    frozen_derivs,
    frozen_kinematics,
    frozen_pack,
    put_modes,
    region,
)
from stickslip.model.integration.tolerances import ADAPTIVE, ATOL, INTEGRATORS, RTOL, check_tolerances
from stickslip.model.jit import inline, kernel, leaf
from stickslip.model.schemes.embedded import (
    ERR_FLOOR,
    MIN_FACTOR,
    PAIRS,
    SAFETY,
    Embedded,
    hermite,
    make_adaptive,
    slope_roots,
)
from stickslip.model.systems.layout import IX, N_CH, N_DOF, N_STATE
from stickslip.model.systems.reduced import DECEL, LAW, T_REF, V0, V_STICK, as_tuple, disc_motion, write_row
from stickslip.model.systems.system import System

#: Events are located to this, in time units (absolute).
ROOT_TOL = 1e-13
#: The longest step: with the midpoint check, a region change lasting 1e-2 cannot hide in one step
#: (the shortest phase of the v = 1 cycle, the slip inside the band, lasts 2.2e-3, but it is the
#: same mode as the slip around it; the stuck phases last 9e-3 and more).
H_MAX = 2e-2
#: A step below this times max(1, |t|) is a failure (the error test cannot be met).
H_MIN = 1e-14
#: A pad's x' peaking inside a step with the Hermite's v_r below this many v_stick is probed there.
BAND_GATE = 3.0
#: Events in a row without a regular step: more is chatter, and the run stops saying so.
MAX_BURST = 1000
#: Slots of the control array the kernel keeps between calls, and of its counters.
T, H, ERR_PREV, CODE_U, CODE_L, N_CTL = 0, 1, 2, 3, 4, 5
EVALS, ACCEPTED, REJECTED, EVENTS, N_STATS = 0, 1, 2, 3, 4
#: Failures the kernel reports (a bad state entry j is reported as 1 + j).
UNDERFLOW, CHATTER = -1, -2


def _frozen_rhs(t, y, par, K, i):  # type: ignore[no-untyped-def]
    """Eqs. (4a-f), (9) in each pad's frozen mode: ds/dt of the array state y into row i of K."""
    ds = frozen_derivs(as_tuple(y), par, frozen_kinematics(t, par))[0]
    for j in range(N_STATE):
        K[i, j] = ds[j]


#: Called (a leaf) by the continuation's segments; inlined into each pair's stages, themselves a leaf
#: (`embedded.make_adaptive`): one copy of the equations per pair, and no call per stage (-12 %).
frozen_rhs, frozen_rhs_inlined = leaf(_frozen_rhs), inline(_frozen_rhs)


@leaf
def sample_row(t, y, par, out_row, fields_row, work):  # type: ignore[no-untyped-def]
    """The trace row of the state y at time t, by the stick law itself (`reduced.write_row`)."""
    write_row(t, y, par, frozen_kinematics(t, par), out_row, fields_row, y)


@inline
def bad_entry(y: np.ndarray, max_abs: float) -> int:
    """The first entry of y that is non-finite or beyond max_abs, or -1."""
    for j in range(y.size):
        if not abs(y[j]) < max_abs:  # catches NaN too
            return j
    return -1


@dataclass(frozen=True)
class AdaptiveField:
    """What the adaptive kernel needs of a system (compiled helpers, each a `leaf`).

    rhs(t, y, par, K, i): ds/dt into row i of K; region(t, y, par, law, v_stick) -> (code of the
    upper pad, of the lower, field evaluations), `modes.region`'s codes; row(t, y, par, out_row,
    fields_row, work): the trace row and the fields (``work``: a scratch array of the state's size).
    """

    kind: str  # the System's kind
    rhs: Callable[..., Any]
    region: Callable[..., Any]
    row: Callable[..., Any]
    laws: tuple[str, ...]  # the friction laws it runs
    modes: bool  # the packed coefficients carry each pad's frozen mode (`modes.frozen_pack`)
    vectorised: bool = False  # a long state: the stages summed over it (`embedded.make_adaptive`)
    xd: int = N_DOF + IX  # where the pads' x' sit in the state (x_u', then x_l')


#: The reduced model and the FD disc, both laws, the stick law's modes frozen.
REDUCED = AdaptiveField("reduced", frozen_rhs_inlined, region, sample_row, ("tanh", "stick"), True)
FD = AdaptiveField(
    "fd", fd_stage_rhs, fd_region, fd_stage_row, ("tanh", "stick"), True, vectorised=True, xd=FD_XD
)


def make_advance(pair: Embedded, key: str, field: AdaptiveField = REDUCED):  # type: ignore[no-untyped-def]
    """The cached kernel ``advance(y, ctl, par, t_end, sample_t, out, fields, stats, max_abs, rtol,
    atol) -> (rows, status)`` of ``pair`` on ``field`` (see the module docstring; ``y``, ``ctl``,
    ``par`` and ``stats`` are updated in place; status 0, `UNDERFLOW`, `CHATTER` or 1 + a bad entry)."""
    stages, error_norm, dense_at, factor = make_adaptive(pair, field.rhs, field.vectorised)
    region, sample_row, modes, xd = field.region, field.row, field.modes, field.xd
    n_s, n_ext = pair.n_stages, pair.n_ext
    n_dense = n_ext - n_s - 1  # the dense output's extra stages
    k_exp = 1.0 / (pair.error_order + 1)

    @inline
    def set_modes(par, cu, cl):  # type: ignore[no-untyped-def]
        if modes:
            put_modes(par, code_mode(cu), code_mode(cl))

    @inline
    def rows_until(t, h, t_hi, y, y_new, K, par, y_s, sample_t, out, fields, row, have_dense, work, stats):  # type: ignore[no-untyped-def]
        """Write the rows of sample times in (t, t_hi] from the step (t, h); returns (row, dense)."""
        while row < sample_t.size and sample_t[row] <= t_hi:
            ts = sample_t[row]
            if ts >= t + h:
                y_s[:] = y_new
            else:
                if not have_dense:
                    stages(t, y, h, par, K, y_s, n_s + 1, n_ext)
                    stats[EVALS] += n_dense
                    have_dense = True
                dense_at((ts - t) / h, y, h, K, y_s)
            sample_row(ts, y_s, par, out[row], fields[row], work)
            row += 1
        return row, have_dense

    @kernel(key, nogil=True)
    def advance(y, ctl, par, t_end, sample_t, out, fields, stats, max_abs, rtol, atol):  # type: ignore[no-untyped-def]
        law, v_stick = int(par[LAW]), par[V_STICK]
        t, h, err_prev = ctl[T], ctl[H], ctl[ERR_PREV]
        cu, cl = int(ctl[CODE_U]), int(ctl[CODE_L])
        if cu < 0:
            cu, cl, ev = region(t, y, par, law, v_stick)
            stats[EVALS] += ev
        set_modes(par, cu, cl)
        t_stop = np.inf
        if par[DECEL] < 0.0:
            t_stop = par[T_REF] - par[V0] / par[DECEL]
        n = y.size
        K = np.zeros((n_ext, n))
        y_new, y_s, y_mid, work = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        stages(t, y, 0.0, par, K, y_s, 0, 1)
        stats[EVALS] += 1
        row, burst, status, rejected = 0, 0, 0, False
        while t < t_end:
            h = min(h, H_MAX)
            h_prop, t_new, at_stop = h, t + h, False
            if t_new >= t_end:
                h, t_new = t_end - t, t_end
            if t < t_stop < t_new + 1e-15:  # end just before the stop: the next step starts there
                h, t_new, at_stop = (t_stop - t) * (1.0 - 1e-15), t_stop, True
            stages(t, y, h, par, K, y_new, 1, n_s + 1)
            stats[EVALS] += n_s
            err = error_norm(y, y_new, h, K, rtol, atol)
            if not err <= 1.0:  # NaN too
                stats[REJECTED] += 1
                rejected = True
                h *= max(MIN_FACTOR, SAFETY * err**-k_exp) if math.isfinite(err) else MIN_FACTOR
                if h < H_MIN * max(1.0, abs(t)):
                    status = UNDERFLOW
                    break
                continue
            have_dense, theta_hi = False, 1.0
            nu, nl, ev = region(t_new, y_new, par, law, v_stick)
            stats[EVALS] += ev
            if nu == cu and nl == cl:  # the cubic Hermite midpoint: a switch there and back
                for j in range(n):
                    y_mid[j] = 0.5 * (y[j] + y_new[j]) + 0.125 * h * (K[0, j] - K[n_s, j])
                mu, ml, ev = region(t + 0.5 * h, y_mid, par, law, v_stick)
                stats[EVALS] += ev
                if mu != cu or ml != cl:
                    theta_hi = 0.5
                    stages(t, y, h, par, K, y_s, n_s + 1, n_ext)
                    stats[EVALS] += n_dense
                    have_dense = True
                    dense_at(0.5, y, h, K, y_s)
                    nu, nl, ev = region(t + 0.5 * h, y_s, par, law, v_stick)
                    stats[EVALS] += ev
            if modes and nu == cu and nl == cl and law == STICK:  # a dip into the band between the probes
                for j in range(xd, xd + 2):
                    p0, p1, m0, m1 = y[j], y_new[j], h * K[0, j], h * K[n_s, j]
                    for th in slope_roots(p0, p1, m0, m1):
                        if th < 0.0 or nu != cu or nl != cl:
                            continue
                        vr = disc_motion(t + th * h, par)[0] - hermite(th, p0, p1, m0, m1)
                        if abs(vr) < BAND_GATE * v_stick:
                            if not have_dense:
                                stages(t, y, h, par, K, y_s, n_s + 1, n_ext)
                                stats[EVALS] += n_dense
                                have_dense = True
                            dense_at(th, y, h, K, y_s)
                            pu, pl, ev = region(t + th * h, y_s, par, law, v_stick)
                            stats[EVALS] += ev
                            if pu != cu or pl != cl:
                                theta_hi, nu, nl = th, pu, pl
            if nu != cu or nl != cl:  # bisect for the switch on the dense output
                if not have_dense:
                    stages(t, y, h, par, K, y_s, n_s + 1, n_ext)
                    stats[EVALS] += n_dense
                    have_dense = True
                lo, hi = 0.0, theta_hi
                while (hi - lo) * h > ROOT_TOL:
                    mid = 0.5 * (lo + hi)
                    dense_at(mid, y, h, K, y_s)
                    pu, pl, ev = region(t + mid * h, y_s, par, law, v_stick)
                    stats[EVALS] += ev
                    if pu == cu and pl == cl:
                        lo = mid
                    else:
                        hi, nu, nl = mid, pu, pl
                h_e = hi * h  # retake the step to the switch, in the old modes
                stages(t, y, h_e, par, K, y_new, 1, n_s + 1)
                stats[EVALS] += n_s
                t_e = t + h_e
                row, _ = rows_until(
                    t, h_e, t_e, y, y_new, K, par, y_s, sample_t, out, fields, row, False, work, stats
                )
                stats[EVENTS] += (1 if nu != cu else 0) + (1 if nl != cl else 0)
                cu, cl, burst = nu, nl, burst + 1
                y[:] = y_new
                t, h = t_e, h_prop
                set_modes(par, cu, cl)
                stages(t, y, 0.0, par, K, y_s, 0, 1)
                stats[EVALS] += 1
                if burst > MAX_BURST:
                    status = CHATTER
                    break
                continue
            row, have_dense = rows_until(
                t, h, t_new, y, y_new, K, par, y_s, sample_t, out, fields, row, have_dense, work, stats
            )
            bad = bad_entry(y_new, max_abs)
            if bad >= 0:
                status = bad + 1
                break
            y[:] = y_new
            K[0, :] = K[n_s, :]
            t, burst = t_new, 0
            stats[ACCEPTED] += 1
            fac = factor(err, err_prev)
            if rejected:  # no growth right after a rejection (Hairer's codes): less hunting where
                fac, rejected = min(fac, 1.0), False  # stability holds the step (the tanh law's stick)
            err_prev = max(err, ERR_FLOOR)
            h = max(h_prop, h * fac) if h < h_prop else h * fac
            if at_stop:
                stats[EVENTS] += 1
                stages(t, y, 0.0, par, K, y_s, 0, 1)  # the field after the stop (dv/dt = 0)
                stats[EVALS] += 1
        ctl[T], ctl[H], ctl[ERR_PREV], ctl[CODE_U], ctl[CODE_L] = t, h, err_prev, cu, cl
        return row, status

    return advance


if tuple(PAIRS) != ADAPTIVE:  # the light module's names are the pairs'
    raise ImportError(f"tolerances.ADAPTIVE {ADAPTIVE} must name the pairs {tuple(PAIRS)}")
#: The adaptive field of each System kind, and its compiled kernel of each pair (`schemes.embedded.PAIRS`;
#: numba compiles a kernel at its first call).
FIELDS = {f.kind: f for f in (REDUCED, FD)}
ADVANCE_OF = {
    kind: {name: make_advance(pair, f"{kind}.adaptive.{name}", f) for name, pair in PAIRS.items()}
    for kind, f in FIELDS.items()
}
#: The reduced model's kernels (the continuation's event-driven map runs them).
ADVANCE = ADVANCE_OF["reduced"]


class AdaptiveStepper:
    """The adaptive integration of one run: its pair, tolerances, step size, modes and counters.

    `simulate.AdaptiveSimulator` advances a run with it; time still counts in grid steps of
    params.dt there, and the rows are those of RK4's grid.
    """

    def __init__(
        self, system: System, integrator: str = "dop853", rtol: float = RTOL, atol: float = ATOL
    ) -> None:
        if integrator not in PAIRS:
            raise ParamError(f"integrator={integrator!r}: must be one of {', '.join(INTEGRATORS)}")
        field = FIELDS.get(system.kind)
        if field is None:
            raise ParamError(
                f"integrator={integrator}: runs model=reduced or fd, not model={system.kind}; use rk4"
            )
        friction = system.params.friction
        if friction not in field.laws:
            raise ParamError(
                f"integrator={integrator}: runs friction={' or '.join(field.laws)} on model={system.kind};"
                f" use rk4 for {friction}"
            )
        check_tolerances(rtol, atol)
        self.integrator, self.rtol, self.atol = integrator, float(rtol), float(atol)
        self.field, self.n_fields = field, system.n_fields
        self.kernel = ADVANCE_OF[system.kind][integrator]
        self.ctl = np.array([0.0, system.params.dt, ERR_FLOOR, -1.0, -1.0])
        self.counts = np.zeros(N_STATS, dtype=np.int64)

    def reset_modes(self) -> None:
        """Take the pads' modes from the state at the next call (after a change of the speed law)."""
        self.ctl[CODE_U] = self.ctl[CODE_L] = -1.0

    def run(
        self, state: np.ndarray, par: np.ndarray, friction: str, t: float, t_end: float, sample_t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int, float]:
        """Integrate ``state`` (in place) from t to t_end: (the rows at sample_t, their fields, status,
        time reached)."""
        out, fields = np.empty((sample_t.size, N_CH)), np.empty((sample_t.size, self.n_fields))
        self.ctl[T] = t
        packed = frozen_pack(par, LAW_CODES[friction]) if self.field.modes else par
        rows, status = self.kernel(
            state, self.ctl, packed, t_end, sample_t, out, fields, self.counts, MAX_ABS, self.rtol, self.atol
        )
        return out[:rows], fields[:rows], int(status), float(self.ctl[T])

    def failure(self, status: int, t_fail: float, state_names: tuple[str, ...]) -> str:
        """The message of a run the kernel stopped with ``status``."""
        where = f"run stopped at t={t_fail:.6g} ({self.integrator}, rtol={self.rtol:g}, atol={self.atol:g})"
        if status == UNDERFLOW:
            return f"{where}: the step size fell below {H_MIN:g} (the error test cannot be met)"
        if status == CHATTER:
            return f"{where}: {MAX_BURST} friction switches in a row without a regular step (chatter)"
        return f"{where}: state {state_names[status - 1]} became non-finite or exceeded {MAX_ABS:g}"

    def stats(self) -> dict[str, object]:
        """What `run --json` reports of the integrator: evaluations, steps and located events."""
        c = self.counts
        return {
            "integrator": self.integrator,
            "rtol": self.rtol,
            "atol": self.atol,
            "rhs_evals": int(c[EVALS]),
            "steps": {"accepted": int(c[ACCEPTED]), "rejected": int(c[REJECTED])},
            "events": int(c[EVENTS]),
        }


__all__ = [
    "ADVANCE", "ADVANCE_OF", "ATOL", "FD", "FIELDS", "INTEGRATORS", "REDUCED", "RTOL", "AdaptiveField",
    "AdaptiveStepper", "check_tolerances", "make_advance",
]  # fmt: skip
