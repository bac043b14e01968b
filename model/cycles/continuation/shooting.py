"""Newton shooting for periodic orbits of a smooth flow, and their pseudo-arclength continuation.

Generic: nothing here knows the stick-slip model. A `Problem` is a `Flow` (the time-T map of an
autonomous vector field at parameter lam, run for many initial states side by side: ensemble
lanes for stickslip, a vectorised RK4 in the tests), its `Field` f(x, lam) and the state's
scales. The unknowns are y = (x, T, lam); the equations are (Seydel, Sec. 7.3; Doedel's notes)

    G(y) = ( phi_T(x; lam) - x ,  <f_ref, x - x_ref> ) = 0          (d + 1 equations)

the orbit closes, and a Poincare phase condition through the previous point, orthogonal to its
flow. `shoot` solves G = 0 at fixed lam by Newton; `continue_branch` follows the branch with the
pseudo-arclength condition <w (y - y_pred), t> = 0 (t the unit tangent in the scaled unknowns
w y, w = (1/scale, 1, 1)). dG/dy comes from central differences of the flow: 2 d perturbed
states and lam +- dlam, all in one call of the flow, so the monodromy d phi_T/dx is a by-product.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace

import numpy as np

#: flow(states (n, d), T, lams (n,)) -> the states (n, d) after time T, each at its own lam.
Flow = Callable[[np.ndarray, float, np.ndarray], np.ndarray]
#: field(x (d,), lam) -> dx/dt.
Field = Callable[[np.ndarray, float], np.ndarray]


#: At fixed lam a Newton step is halved up to this many times until it lowers the residual, so that a
#: cold start (e.g. a settled stick-slip run) is not thrown onto a neighbouring cycle.
BACKTRACK = 6
#: The last step of a branch is shortened to end this share of the way to the range's edge.
EDGE_MARGIN = 0.98
EDGE_TRIES = 3


class ShootingError(RuntimeError):
    """Newton did not close the orbit (the message says how far it got)."""


@dataclass(frozen=True)
class Settings:
    """Tolerances and step control of the shooting and the continuation (scaled units)."""

    tol: float = 1e-10  # Newton stops below this scaled residual
    max_newton: int = 10  # Newton steps per point
    fd_rel: float = 1e-6  # central-difference step of each state entry, times its scale
    fd_lam: float = 1e-6  # ... of lam (absolute)
    ds: float = 0.05  # first arclength step
    ds_min: float = 1e-4
    ds_max: float = 0.5
    grow: float = 1.5  # step growth after a point that took <= fast_newton Newton steps
    fast_newton: int = 3
    jump_ds: float = 1e-2  # above this step, `fold_parity` changing without a fold is a branch jump


@dataclass(frozen=True)
class Orbit:
    """A periodic orbit through x (on the section), period T at parameter lam, linearised there."""

    x: np.ndarray
    period: float
    lam: float
    closure: np.ndarray  # phi_T(x) - x
    monodromy: np.ndarray  # d phi_T / dx (central differences)
    dphi_dlam: np.ndarray  # d phi_T / d lam
    f_end: np.ndarray  # f(phi_T(x)) = d phi_T / dT
    residual: float  # max_j |phi_T(x) - x|_j / scale_j
    newton_steps: int = 0

    @property
    def multipliers(self) -> np.ndarray:
        """Floquet multipliers (eigenvalues of the monodromy), largest modulus first."""
        mu = np.linalg.eigvals(self.monodromy)
        return mu[np.argsort(-np.abs(mu))]


def section_normal(d: int, section: int) -> np.ndarray:
    """The unit normal of the fixed Poincare section x[section] = 0 in a d-state."""
    e = np.zeros(d)
    e[section] = 1.0
    return e


@dataclass(frozen=True)
class Problem:
    """A flow, its field and the state's scales (the residual and the FD steps are relative to them)."""

    flow: Flow
    field: Field
    scale: np.ndarray
    section: int | None = None  # the fixed Poincare section x[section] = 0 (None: through the last point)

    def phase_normal(self, x: np.ndarray, lam: float) -> np.ndarray:
        """The phase condition's normal at x: the flow f(x) (a section through the previous point,
        orthogonal to its flow: Seydel's, Sec. 7.3), or with ``section`` the unit vector of the
        fixed section x[section] = 0 (one hyperplane for every point: where the orbit is cut does
        not depend on the steps taken)."""
        if self.section is None:
            return self.field(x, lam)
        return section_normal(x.size, self.section)

    @property
    def weights(self) -> np.ndarray:
        """w of the scaled unknowns w y = (x / scale, T, lam)."""
        return np.concatenate([1.0 / self.scale, [1.0, 1.0]])

    def linearise(self, x: np.ndarray, period: float, lam: float, st: Settings) -> Orbit:
        """phi_T(x) and its derivatives by x, T and lam (central differences, one flow call)."""
        d = x.size
        eps = st.fd_rel * self.scale
        states = np.vstack([x, x + np.diag(eps), x - np.diag(eps), x, x])
        lams = np.full(len(states), lam)
        lams[-2], lams[-1] = lam + st.fd_lam, lam - st.fd_lam
        ends = self.flow(states, period, lams)
        mono = (ends[1 : 1 + d] - ends[1 + d : 1 + 2 * d]).T / (2.0 * eps)
        dlam = (ends[-2] - ends[-1]) / (2.0 * st.fd_lam)
        closure = ends[0] - x
        res = float(np.max(np.abs(closure) / self.scale))
        return Orbit(x, period, lam, closure, mono, dlam, self.field(ends[0], lam), res)

    def jacobian(self, orb: Orbit, f_ref: np.ndarray) -> np.ndarray:
        """dG/d(x, T, lam): (d + 1) x (d + 2), the last row the phase condition <f_ref, dx>."""
        d = orb.x.size
        jac = np.zeros((d + 1, d + 2))
        jac[:d, :d] = orb.monodromy - np.eye(d)
        jac[:d, d] = orb.f_end
        jac[:d, d + 1] = orb.dphi_dlam
        jac[d, :d] = f_ref
        return jac


def _pack(orb: Orbit) -> np.ndarray:
    return np.concatenate([orb.x, [orb.period, orb.lam]])


def shoot(problem: Problem, x: np.ndarray, period: float, lam: float, st: Settings = Settings(),
          x_ref: np.ndarray | None = None, f_ref: np.ndarray | None = None) -> Orbit:  # fmt: skip
    """Newton on G(x, T) = 0 at fixed lam, damped (each step halved until the residual falls, at
    most BACKTRACK times); the phase condition through x_ref (default x) with normal f_ref
    (default f(x)). Raises ShootingError if it does not reach ``st.tol``."""
    if x_ref is None:
        x_ref = x.copy()
        if problem.section is not None:
            x_ref[problem.section] = 0.0
    f_ref = problem.phase_normal(x, lam) if f_ref is None else f_ref
    return _newton(problem, x, period, lam, st, x_ref, f_ref, None)


def _newton(problem: Problem, x: np.ndarray, period: float, lam: float, st: Settings, x_ref: np.ndarray,
            f_ref: np.ndarray, arc: tuple[np.ndarray, np.ndarray] | None) -> Orbit:  # fmt: skip
    """Newton on G = 0, with lam fixed (arc None) or the arclength row <w (y - y_pred), t> = 0."""
    d = x.size
    w = problem.weights
    orb = problem.linearise(x, period, lam, st)
    for k in range(st.max_newton):
        phase = float(f_ref @ (orb.x - x_ref))
        if orb.residual < st.tol and abs(phase) <= st.tol * float(np.linalg.norm(f_ref * problem.scale)):
            return replace(orb, newton_steps=k)
        jac = problem.jacobian(orb, f_ref)
        g = np.concatenate([orb.closure, [phase]])
        if arc is None:
            delta = np.linalg.solve(jac[:, : d + 1], -g)
            step = np.concatenate([delta, [0.0]])
        else:
            y_pred, t = arc
            row = t * w
            a = np.vstack([jac, row])
            b = -np.concatenate([g, [row @ (_pack(orb) - y_pred)]])
            step = np.linalg.solve(a, b)
        if not np.all(np.isfinite(step)):
            break
        new = None
        for _ in range(BACKTRACK if arc is None else 1):  # at fixed lam: damped (Armijo-free halving)
            y = _pack(orb) + step
            if y[d] > 0.0:
                new = problem.linearise(y[:d], float(y[d]), float(y[d + 1]), st)
                if arc is not None or new.residual < orb.residual:
                    break
            step = 0.5 * step
        if new is None or not np.isfinite(new.residual):
            break
        orb = new
    phase = float(f_ref @ (orb.x - x_ref))
    if orb.residual < st.tol:
        return replace(orb, newton_steps=st.max_newton)
    raise ShootingError(
        f"shooting did not converge at lam = {orb.lam:.6g}: residual {orb.residual:.2e} after "
        f"{st.max_newton} Newton steps (tolerance {st.tol:.0e})"
    )


def tangent(problem: Problem, orb: Orbit, f_ref: np.ndarray, t_prev: np.ndarray) -> np.ndarray:
    """The unit tangent of the branch at orb in the scaled unknowns, oriented along t_prev:
    the null vector of dG/dy (solved with the bordering row t_prev)."""
    w = problem.weights
    jac = problem.jacobian(orb, f_ref) / w[None, :]  # d G / d(w y)
    a = np.vstack([jac, t_prev])
    t = np.linalg.solve(a, np.concatenate([np.zeros(jac.shape[0]), [1.0]]))
    t /= np.linalg.norm(t)
    return t if t @ t_prev >= 0.0 else -t


@dataclass(frozen=True)
class Step:
    """One point of a branch with the tangent there (scaled unknowns) and the arclength step taken."""

    orbit: Orbit
    tangent: np.ndarray
    ds: float


def continue_branch(problem: Problem, orb: Orbit, t0: np.ndarray, lam_min: float, lam_max: float,
                    max_points: int, st: Settings = Settings(),
                    f_ref0: np.ndarray | None = None,
                    stop: Callable[[Step], bool] | None = None) -> Iterator[Step]:  # fmt: skip
    """Pseudo-arclength continuation from the orbit ``orb`` along the unit tangent t0 (scaled
    unknowns, Keller's method): predictor y + ds t, Newton corrector on G = 0 and
    <w (y - y_pred), t> = 0 with the phase condition through the previous point, ds halved on a
    failure and grown by ``st.grow`` after an easy point. Yields each point (the first is ``orb``)
    until lam leaves [lam_min, lam_max] (the last step shortened to end just inside), max_points,
    ``stop(step)`` or ds falls below ds_min."""
    w = problem.weights
    t = t0 / np.linalg.norm(t0)
    f_ref = problem.phase_normal(orb.x, orb.lam) if f_ref0 is None else f_ref0
    ds = st.ds
    yield Step(orb, t, ds)
    for _ in range(max_points - 1):
        while True:
            y_pred = _pack(orb) + ds * t / w
            try:
                new = _newton(problem, y_pred[:-2], float(y_pred[-2]), float(y_pred[-1]), st, orb.x, f_ref,
                              (y_pred, t))  # fmt: skip
                dist = np.linalg.norm(w * (_pack(new) - _pack(orb)))
                if dist < 2.0 * ds and not (ds > st.jump_ds and _jumped(problem, orb, t, new)):
                    break  # not jumped onto another branch
            except (ShootingError, np.linalg.LinAlgError):
                pass
            ds *= 0.5
            if ds < st.ds_min:
                return
        edge = not lam_min <= new.lam <= lam_max
        step_ds = ds
        for _ in range(EDGE_TRIES):  # shorten the last step so that it ends just inside the range
            if lam_min <= new.lam <= lam_max:
                break
            end = lam_min if new.lam < lam_min else lam_max
            step_ds *= min(max(EDGE_MARGIN * (end - orb.lam) / (new.lam - orb.lam), 0.05), 1.0)
            y_pred = _pack(orb) + step_ds * t / w
            try:
                new = _newton(problem, y_pred[:-2], float(y_pred[-2]), float(y_pred[-1]), st, orb.x, f_ref,
                              (y_pred, t))  # fmt: skip
            except (ShootingError, np.linalg.LinAlgError):
                break  # keep the point outside: the caller drops it
        f_new = problem.phase_normal(new.x, new.lam)
        t = tangent(problem, new, f_new, t)
        orb, f_ref = new, f_new
        step = Step(orb, t, ds)
        yield step
        if edge or (stop is not None and stop(step)):
            return
        if new.newton_steps <= st.fast_newton:
            ds = min(ds * st.grow, st.ds_max)


def fold_parity(orb: Orbit) -> float:
    """The sign of the product of (mu - 1) over the multipliers but the trivial one (the one nearest
    1): it changes only where a real multiplier crosses +1, at a fold or a branch point (Seydel,
    Sec. 7.4's test functions). 0 for an orbit without a monodromy (a Hopf start's)."""
    if not np.any(orb.monodromy):
        return 0.0
    mu = np.linalg.eigvals(orb.monodromy)
    rest = np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))
    return float(np.sign(np.prod(rest - 1.0).real))


def _jumped(problem: Problem, orb: Orbit, t: np.ndarray, new: Orbit) -> bool:
    """Whether a step from ``orb`` (tangent t) to ``new`` changed `fold_parity` without passing a
    fold (the tangent's lam component keeping its sign): near a fold of cycles the stable and the
    unstable branch lie close, and a long step can land on the other one."""
    p_old, p_new = fold_parity(orb), fold_parity(new)
    if p_old == 0.0 or p_new == 0.0 or p_old == p_new:
        return False
    t_new = tangent(problem, new, problem.phase_normal(new.x, new.lam), t)
    return bool(np.sign(t_new[-1]) == np.sign(t[-1]))


def corrector(problem: Problem, step: Step, ds: float, st: Settings = Settings()) -> Step:
    """One pseudo-arclength step of length ds from ``step`` (predictor and Newton corrector)."""
    w = problem.weights
    orb, t = step.orbit, step.tangent
    y_pred = _pack(orb) + ds * t / w
    f_ref = problem.phase_normal(orb.x, orb.lam)
    new = _newton(problem, y_pred[:-2], float(y_pred[-2]), float(y_pred[-1]), st, orb.x, f_ref, (y_pred, t))
    return Step(new, tangent(problem, new, problem.phase_normal(new.x, new.lam), t), ds)


def refine(problem: Problem, a: Step, b: Step, value: Callable[[Step], float], st: Settings = Settings(),
           tol: float = 1e-9, max_iter: int = 12) -> Step:  # fmt: skip
    """The point between two branch points where ``value`` changes sign: Illinois-modified regula
    falsi in the arclength along the chord from ``a`` to ``b`` (each try one `corrector` step from
    ``a`` on the hyperplane normal to the chord, which holds ``b`` at the chord's length: the
    bracket is exact however far the branch curves between the two; a bisection step where that
    corrector fails)."""
    chord = problem.weights * (_pack(b.orbit) - _pack(a.orbit))
    s_b = float(np.linalg.norm(chord))
    s_a, fa, fb = 0.0, value(a), value(b)
    base, best = Step(a.orbit, chord / s_b, 0.0), (a if abs(fa) < abs(fb) else b)
    best_f = min(abs(fa), abs(fb))
    side = 0
    for _ in range(max_iter):
        s = s_a - fa * (s_b - s_a) / (fb - fa)
        try:
            c = corrector(problem, base, s, st)
        except (ShootingError, np.linalg.LinAlgError):  # fall back on bisection for this try
            s = 0.5 * (s_a + s_b)
            c = corrector(problem, base, s, st)
        fc = value(c)
        if abs(fc) < best_f:
            best, best_f = c, abs(fc)
        if abs(fc) < tol:
            break
        if (fc > 0.0) == (fa > 0.0):
            s_a, fa = s, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            s_b, fb = s, fc
            if side == 1:
                fa *= 0.5
            side = 1
    return best


def fold_value(step: Step) -> float:
    """d lam / ds of the unit tangent: zero at a fold."""
    return float(step.tangent[-1])


def hopf_start(x_eq: np.ndarray, q: np.ndarray, omega: float, lam: float, scale: np.ndarray,
               section: int | None = None) -> tuple[Orbit, np.ndarray, np.ndarray]:  # fmt: skip
    """The zero-amplitude cycle at a Hopf point (eigenvalue i omega, eigenvector q): the orbit
    (x_eq, 2 pi / omega, lam), the branch tangent (Re q in the scaled state, T and lam not
    moving: the first-order Hopf cycle) and the phase normal (the cycle's velocity at phase 0,
    -omega Im q). With a fixed ``section`` the phase of q puts phase 0 on it (Re q[section] = 0),
    crossing it downwards (x[section] decreasing, as at the maximum of the coordinate whose rate
    it is), and the normal is the section's."""
    d = x_eq.size
    q = q / scale
    if section is None:
        theta = 0.5 * np.angle(np.sum(q * q))  # the phase of q that makes Re q and Im q orthogonal
        q = q * np.exp(-1j * theta)
        if np.linalg.norm(q.real) < np.linalg.norm(q.imag):
            q = q * 1j
    else:
        q = q * np.exp(-1j * (np.angle(q[section]) - 0.5 * np.pi))  # q[section] = i |q[section]|
    re = np.real(q)
    nrm = float(np.linalg.norm(re))
    t0 = np.concatenate([re / nrm, [0.0, 0.0]])
    zero = np.zeros((d, d))
    orb = Orbit(x_eq.copy(), 2.0 * np.pi / omega, lam, np.zeros(d), zero, np.zeros(d), np.zeros(d), 0.0)
    if section is None:
        return orb, t0, -omega * np.imag(q) * scale
    return orb, t0, section_normal(d, section)


__all__ = [
    "Field", "Flow", "Orbit", "Problem", "Settings", "ShootingError", "Step",
    "continue_branch", "corrector", "fold_parity", "fold_value", "hopf_start", "refine", "section_normal",
    "shoot", "tangent",
]  # fmt: skip
