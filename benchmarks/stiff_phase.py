"""Where dop853's work on the tanh law goes: into the near-stick phases, which are stiff and fast at
once (docs/integration.md, "The tanh law's near-stick phases").

    .venv/bin/python benchmarks/stiff_phase.py

Prints, for the tanh law at v = 1 from the default start:

* each method's stability boundary on the negative real axis, and per evaluation;
* the largest eigenvalues of the field's Jacobian (central differences of `adaptive.frozen_rhs`)
  at states on the run: slipping, near the stick (|v_r| < 1e-2), stuck (|v_r| < 1e-4);
* where dop853's evaluations go at rtol 1e-8: the times where a pad's |v_r| crosses NEAR found on a
  run cut into calls of PROBE, then the run made again in one call per phase (each call restarts
  from a fresh first stage: its total is printed beside the one-call run's);
* the same near-stick phases, each from a tight run's state at its start, by dop853 and by scipy's
  Radau (order 5, L-stable, its Jacobian by differences: 14 evaluations each): steps, evaluations
  and the largest error at the phases' ends. An implicit method is not held by the stiff
  eigenvalue; if it takes as many steps, the steps are held by accuracy (the fast dynamics of the
  entry into the stick and the exit from it), and a stiff method is no remedy;
* the evaluations of one call against the tanh law's eps (the stuck rate scales as 1/eps).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from stickslip.model.description.friction import LAW_CODES
from stickslip.model.description.params import Params
from stickslip.model.integration.adaptive import AdaptiveStepper, frozen_rhs
from stickslip.model.integration.modes import frozen_pack
from stickslip.model.schemes.embedded import PAIRS
from stickslip.model.systems.build import build
from stickslip.model.systems.layout import IX, N_DOF
from stickslip.model.systems.system import System

PROBE = 1e-3  # time units per call of the run that finds the phases
NEAR = 0.05  # |v_r| below this at a chunk's start or end: the chunk is near-stick
T_END = 10.0
RTOL = 1e-8
_XD = slice(N_DOF + IX, N_DOF + IX + 2)  # the pads' x'
MOTION = np.r_[IX, IX + 1, N_DOF + IX, N_DOF + IX + 1]  # the pads' x and x' (work_precision's error)


def real_axis_boundary(a: np.ndarray, b: np.ndarray) -> float:
    """Where |R(z)| first exceeds 1 on the negative real axis, R(z) = 1 + z b.(I - z A)^-1 1."""
    ones, eye = np.ones(b.size), np.eye(b.size)
    for z in np.arange(-1e-3, -20.0, -1e-3):
        if abs(1.0 + z * b @ np.linalg.solve(eye - z * a, ones)) > 1.0:
            return float(z)
    return float("-inf")


def jacobian_eigs(t: float, y: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """Eigenvalues of d(ds/dt)/ds at (t, y) by central differences, largest modulus last."""
    k, jac = np.zeros((2, y.size)), np.zeros((y.size, y.size))
    for j in range(y.size):
        d = 1e-7 * max(1e-3, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += d
        ym[j] -= d
        frozen_rhs(t, yp, packed, k, 0)
        frozen_rhs(t, ym, packed, k, 1)
        jac[:, j] = (k[0] - k[1]) / (2.0 * d)
    ev = np.linalg.eigvals(jac)
    return ev[np.argsort(np.abs(ev))]


def one_call(params: Params) -> int:
    """dop853's evaluations from t = 0 to T_END in one call."""
    system = build(params)
    stepper = AdaptiveStepper(system, "dop853", RTOL, RTOL * 1e-2)
    par = system.with_speed_law(params.v, params.decel, 0.0, 0.0)
    stepper.run(system.initial_state(), par, params.friction, 0.0, T_END, np.empty(0))
    return int(stepper.counts[0])


def phases(system: System, par: np.ndarray, packed: np.ndarray, cuts: list[float]) -> None:
    """The near-stick phases [cuts[0], cuts[1]], [cuts[2], cuts[3]], ... by dop853 and scipy's Radau."""
    tight = AdaptiveStepper(system, "dop853", 1e-13, 1e-15)
    state, t, starts = system.initial_state(), 0.0, []
    for c in cuts:
        t = tight.run(state, par, "tanh", t, c, np.empty(0))[3]
        starts.append(state.copy())
    scale = np.maximum(np.abs(np.array(starts)).max(axis=0), 1e-300)
    k = np.zeros((1, state.size))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        frozen_rhs(t, y, packed, k, 0)
        return k[0].copy()

    spans = [(cuts[i], cuts[i + 1], starts[i], starts[i + 1]) for i in range(0, len(cuts) - 1, 2)]
    print(f"the {len(spans)} near-stick phases, each from a tight run's state at its start:")
    for method, tol in (("dop853", 1e-7), ("dop853", 1e-8), ("Radau", 1e-7), ("Radau", 1e-8)):
        steps = evals = jac = 0
        err = 0.0
        for t0, t1, y0, y1 in spans:
            if method == "dop853":
                stepper, y = AdaptiveStepper(system, "dop853", tol, tol * 1e-2), y0.copy()
                stepper.run(y, par, "tanh", t0, t1, np.empty(0))
                c = stepper.counts
                steps, evals = steps + int(c[1] + c[2]), evals + int(c[0])
            else:
                r = solve_ivp(f, (t0, t1), y0, method="Radau", rtol=tol, atol=tol * 1e-2)
                y, steps, jac = r.y[:, -1], steps + r.t.size - 1, jac + r.njev
                evals += r.nfev + y.size * r.njev
            err = max(err, float(np.max(np.abs(y[MOTION] - y1[MOTION]) / scale[MOTION])))
        extra = f" ({jac} Jacobians)" if jac else ""
        print(
            f"  {method:6s} rtol {tol:.0e}: {steps:5d} steps, {evals:6d} evaluations{extra}, error {err:.1e}"
        )


def main() -> None:
    print("stability boundary on the negative real axis (and per evaluation):")
    print(f"  rk4     -2.785  ({2.785 / 4:.3f} per evaluation)")
    for name, pair in PAIRS.items():
        n = pair.n_stages
        z = real_axis_boundary(pair.a[:n, :n], pair.b)
        print(f"  {name:7s} {z:.3f}  ({-z / n:.3f} per evaluation, {n} a step)")

    params = Params({"friction": "tanh", "v": 1.0, "t_end": T_END})
    system = build(params)
    par = system.with_speed_law(params.v, params.decel, 0.0, 0.0)
    packed = frozen_pack(par, LAW_CODES["tanh"])
    # the times where a pad's |v_r| crosses NEAR, from a run cut into calls of PROBE
    stepper = AdaptiveStepper(system, "dop853", RTOL, RTOL * 1e-2)
    state, t, cuts, was_near, shown = system.initial_state(), 0.0, [], False, set()
    for t_end in np.arange(1, round(T_END / PROBE) + 1) * PROBE:
        t = stepper.run(state, par, "tanh", t, float(t_end), np.empty(0))[3]
        vr = float(np.min(np.abs(params.v - state[_XD])))
        if (vr < NEAR) != was_near:
            cuts.append(t)
            was_near = not was_near
        kind = "stuck" if vr < 1e-4 else ("near" if vr < 1e-2 else ("slipping" if vr > 0.5 else ""))
        if t > 5.0 and kind and kind not in shown:
            shown.add(kind)
            ev = jacobian_eigs(t, state, packed)
            big = ", ".join(f"{e.real:.4g}{e.imag:+.3g}j" for e in ev[-4:])
            print(f"  {kind:8s} t = {t:.3f}, pads' |v_r| {vr:.2e}: largest eigenvalues {big}")
    # then one call per phase: evaluations near-stick and away from it
    stepper = AdaptiveStepper(system, "dop853", RTOL, RTOL * 1e-2)
    state, t, spent = system.initial_state(), 0.0, {True: 0, False: 0}
    time_near, near = 0.0, False
    for t_end in [*cuts, T_END]:
        before = int(stepper.counts[0])
        t0, t = t, stepper.run(state, par, "tanh", t, t_end, np.empty(0))[3]
        spent[near] += int(stepper.counts[0]) - before
        time_near += (t - t0) if near else 0.0
        near = not near
    total = spent[True] + spent[False]
    print(
        f"dop853 at rtol {RTOL:g}: {one_call(params)} evaluations in one call, {total} in"
        f" {len(cuts) + 1} calls cut where a pad's |v_r| crosses {NEAR:g}; near-stick {spent[True]}"
        f" = {spent[True] / total:.0%} of them in {time_near / T_END:.0%} of the time"
    )
    phases(system, par, packed, cuts)
    for eps in (1e-3, 3e-3, 1e-2, 3e-2):
        print(f"  eps = {eps:g}: {one_call(params.with_(eps=eps))} evaluations in one call")


if __name__ == "__main__":
    main()
