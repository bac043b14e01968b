"""The continuation's limits and defaults that the command line reads before the continuation is
imported (a light module: `app.continuation.cli` reads it at start-up)."""

#: `hopf.hopf_point` brackets the critical speed (or the range's middle) by this either side, and the
#: relative equilibrium it linearises about exists only for v > 0: the lowest v_min is this too.
HOPF_BRACKET = 0.05

#: The flow each law is shot on unless an integrator is named (`cycles.continue_cycles`, `stickslip
#: continue`): the tanh law on the RK4 map (its pinned numbers, docs/continuation.md), the stick law
#: on the event-driven one (the stepped map steps across its switches: first order, and its
#: saltation had to guess the events from the trace).
LAW_INTEGRATOR = {"tanh": "rk4", "stick": "dop853"}

__all__ = ["HOPF_BRACKET", "LAW_INTEGRATOR"]
