"""The continuation's speed limits that the command line checks before the continuation is imported
(a light module: `app.continuation.cli` reads it at start-up)."""

#: `hopf.hopf_point` brackets the critical speed (or the range's middle) by this either side, and the
#: relative equilibrium it linearises about exists only for v > 0: the lowest v_min is this too.
HOPF_BRACKET = 0.05

__all__ = ["HOPF_BRACKET"]
