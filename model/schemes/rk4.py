"""One explicit Runge-Kutta integrator for every system: the method is data, the kernels are built.

The paper integrates with the classical fourth-order Runge-Kutta method; `RK4` is its Butcher
tableau. In the numbakit-ode style, a builder closes over a system's operations and returns a
compiled function:

* `make_step(rhs, axpy)`: one step of the tableau. The single-run chunk below and the
  ensemble's vector lanes (`ensemble.lanes`) both use it.
* `make_chunk(ops, key)`: the cached kernel that advances a state by many steps in one call,
  writes a decimated trace row every ``every`` steps, and stops before a step that would leave
  the state non-finite or beyond ``max_abs``, saying which entry.

A system's operations (`Ops`) come in one of two flavours, and the same step serves both:

* value states (the reduced model's 14 states, a tuple that stays in registers): ``rhs``
  returns ``(k, aux)``, ``axpy`` returns ``y + h k`` as a tuple and the work arrays are unused;
* array states (the FD disc's 12 + 2p): ``rhs`` writes k into the array it is handed and
  returns only ``aux``; ``stage`` and ``finish`` write the accumulator (``spare``, the array
  the new state is built in) and the stage state into their arrays and return nothing, and
  ``accept`` swaps the new state with the old one's storage (no copy). The fixed work arrays
  (``ws``: k, stage state, and what the blow-up test needs) stay one tuple that is never
  rebuilt, and the two swapped arrays stay two variables: an array that the kernel's helpers
  return, or a tuple of arrays rebuilt every step, costs reference counts (atomic operations)
  in the hot loop. That made the FD step 5 % slower than the hand-written loop it replaced;
  this layout is within 1-2 % of it (benchmarks/ab_fd.py, docs/architecture.md).

The stage times come from the tableau's nodes c = (0, 1/2, 1/2, 1): the system's ``clock``
(the disc's speed law and contact position) is evaluated at t + dt/2 once for both middle
stages, and its value at t + dt is the next step's at t.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stickslip.model.jit import inline, kernel


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta method whose stage i uses only stage i - 1 (a_ij = 0 for j < i - 1)."""

    name: str
    c: tuple[float, ...]  # nodes
    a: tuple[float, ...]  # sub-diagonal a_{i, i-1}, i = 2..s
    b: tuple[float, ...]  # weights
    order: int


#: The classical Runge-Kutta method (the paper's integrator).
RK4 = Tableau(
    "classical RK4", c=(0.0, 0.5, 0.5, 1.0), a=(0.5, 0.5, 1.0), b=(1 / 6, 1 / 3, 1 / 3, 1 / 6), order=4
)


def make_step(
    rhs: Callable[..., Any],
    axpy: Callable[..., Any],
    tableau: Tableau = RK4,
    stage: Callable[..., Any] | None = None,
    finish: Callable[..., Any] | None = None,
) -> Callable[..., Any]:
    """One step of ``tableau`` for ``rhs(y, par, kin, k_out) -> (k, aux)``.

    The returned helper ``step(y, dt, par, kin0, kin_half, kin1, ws, spare) -> (y_new, aux)``
    takes the system's clock at t, t + dt/2 and t + dt; ``aux`` is the first stage's (the contact
    values at y). ``ws`` is the work tuple (k, stage state, ...) and ``spare`` the array the new
    state is accumulated in (unused by value states). An array system passes
    ``stage(y, acc, k, b_dt, a_dt, out, yi)``, which writes ``acc + b_dt k`` into ``out`` and
    ``y + a_dt k`` into ``yi`` in one pass over the state (the same arithmetic as two axpys), and
    ``finish(acc, h, k, ws)``, the last accumulation ``acc += h k`` in place, which may keep what
    the blow-up test needs (e.g. sum |y|) in ``ws``; its ``rhs(y, par, kin, k) -> aux`` writes k.
    """
    if tableau.c != (0.0, 0.5, 0.5, 1.0) or len(tableau.b) != 4:
        raise ValueError(f"{tableau.name}: the step is built for four stages at c = (0, 1/2, 1/2, 1)")
    a21, a32, a43 = tableau.a
    b1, b2, b3, b4 = tableau.b

    if stage is not None:
        if finish is None:
            raise ValueError("an array system's fused step needs both stage and finish")

        @inline
        def fused_step(y, dt, par, kin0, kin_half, kin1, ws, acc):  # type: ignore[no-untyped-def]
            k, yi = ws[0], ws[1]
            aux = rhs(y, par, kin0, k)
            stage(y, y, k, b1 * dt, a21 * dt, acc, yi)
            rhs(yi, par, kin_half, k)
            stage(y, acc, k, b2 * dt, a32 * dt, acc, yi)
            rhs(yi, par, kin_half, k)
            stage(y, acc, k, b3 * dt, a43 * dt, acc, yi)
            rhs(yi, par, kin1, k)
            finish(acc, b4 * dt, k, ws)
            return acc, aux

        return fused_step

    @inline
    def step(y, dt, par, kin0, kin_half, kin1, ws, spare):  # type: ignore[no-untyped-def]
        k, aux = rhs(y, par, kin0, ws[0])
        acc = axpy(y, b1 * dt, k, spare)
        k = rhs(axpy(y, a21 * dt, k, ws[1]), par, kin_half, ws[0])[0]
        acc = axpy(acc, b2 * dt, k, spare)
        k = rhs(axpy(y, a32 * dt, k, ws[1]), par, kin_half, ws[0])[0]
        acc = axpy(acc, b3 * dt, k, spare)
        k = rhs(axpy(y, a43 * dt, k, ws[1]), par, kin1, ws[0])[0]
        return axpy(acc, b4 * dt, k, spare), aux

    return step


@dataclass(frozen=True)
class Ops:
    """What the integrator needs of a system (all numba helpers; see the module docstring).

    clock(t, par) -> kin; rhs(y, par, kin, k_out) -> (k, aux) (an array system's: -> aux);
    axpy(y, h, k, out) -> y + h k; workspace(state) -> (ws, spare); load(state, ws) -> y;
    store(y, state); accept(y, y_new, spare) -> (y, spare);
    first_bad(y, max_abs, ws) -> index of an entry that is non-finite or beyond max_abs, or -1;
    write_row(t, y, par, kin, row, fields_row, ws) -> None (one trace row and its field values).
    """

    clock: Callable[..., Any]
    rhs: Callable[..., Any]
    axpy: Callable[..., Any]
    workspace: Callable[..., Any]
    load: Callable[..., Any]
    store: Callable[..., Any]
    accept: Callable[..., Any]
    first_bad: Callable[..., Any]
    write_row: Callable[..., Any]
    stage: Callable[..., Any] | None = None  # an array system's accumulate-and-stage (`make_step`)
    finish: Callable[..., Any] | None = None  # an array system's last accumulation, with stage


def make_chunk(ops: Ops, key: str, tableau: Tableau = RK4) -> Callable[..., tuple[int, int, int]]:
    """The cached kernel ``chunk(state, t_origin, step0, dt, n_steps, every, par, out, fields, max_abs)``.

    ``step0`` steps of the run are already done: step n of this call runs from
    t_origin + (step0 + n) dt, so chunking never changes the time grid. A row goes to ``out``
    (and the system's field values to ``fields``) after every ``every``-th step of the run.
    ``state`` is advanced in place. Returns (steps done, rows written, 1 + index of the failing
    state entry or 0).
    """
    step = make_step(ops.rhs, ops.axpy, tableau, ops.stage, ops.finish)
    clock, workspace, load, store = ops.clock, ops.workspace, ops.load, ops.store
    accept, first_bad, write_row = ops.accept, ops.first_bad, ops.write_row

    @kernel(key, nogil=True)
    def chunk(state, t_origin, step0, dt, n_steps, every, par, out, fields, max_abs):  # type: ignore[no-untyped-def]
        ws, spare = workspace(state)
        y = load(state, ws)
        rows = 0
        countdown = every - step0 % every  # steps until the next row (no division in the loop)
        kin0 = clock(t_origin + step0 * dt, par)
        for n in range(n_steps):
            t = t_origin + (step0 + n) * dt
            t1 = t_origin + (step0 + n + 1) * dt
            kin_half = clock(t + 0.5 * dt, par)
            kin1 = clock(t1, par)
            new = step(y, dt, par, kin0, kin_half, kin1, ws, spare)[0]
            bad = first_bad(new, max_abs, ws)
            if bad >= 0:
                store(y, state)
                return n, rows, bad + 1
            y, spare = accept(y, new, spare)
            kin0 = kin1
            countdown -= 1
            if countdown == 0:
                countdown = every
                write_row(t1, y, par, kin1, out[rows], fields[rows], ws)
                rows += 1
        store(y, state)
        return n_steps, rows, 0

    return chunk


def make_row(ops: Ops, key: str) -> Callable[..., None]:
    """The cached kernel ``row(t, state, par, out_row, fields_row)``: the trace row of one state."""
    clock, workspace, load, write_row = ops.clock, ops.workspace, ops.load, ops.write_row

    @kernel(key)
    def row(t, state, par, out_row, fields_row):  # type: ignore[no-untyped-def]
        ws = workspace(state)[0]
        write_row(t, load(state, ws), par, clock(t, par), out_row, fields_row, ws)

    return row


__all__ = ["RK4", "Ops", "Tableau", "make_chunk", "make_row", "make_step"]
