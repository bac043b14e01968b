"""stickslip for notebooks and scripts: the few names a study needs (docs/api.md).

    import stickslip as ss
    r = ss.simulate(ss.Params(v=1.0), t_end=50)
    r["x1"], r.pads.upper.x        # the upper pad's x (the paper's x1), against r["t"]
    ss.eig(ss.Params(), v=2.0).eigenvalues
    ss.critical_speed(ss.Params())  # 1.2476

Everything here is public and stable; every other module of stickslip is internal. The names
load on first use (``import stickslip`` imports no numba, no viewer), so a script pays only for
what it calls.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> (module, attribute)
_PUBLIC = {
    "Params": ("stickslip.model.description.params", "Params"),
    "ParamError": ("stickslip.model.description.params", "ParamError"),
    "Units": ("stickslip.model.description.units", "Units"),
    "simulate": ("stickslip.model.integration.simulate", "simulate"),
    "Result": ("stickslip.model.integration.simulate", "Result"),
    "Status": ("stickslip.model.integration.simulate", "Status"),
    "SYMBOLS": ("stickslip.model.systems.layout", "SYMBOLS"),
    "eig": ("stickslip.studies", "eig"),
    "critical_speed": ("stickslip.model.analysis.stability", "critical_speed"),
    "campbell": ("stickslip.model.analysis.stability", "campbell"),
    "x_mode": ("stickslip.model.analysis.stability", "x_mode"),
    "summarize": ("stickslip.model.analysis.regime", "summarize"),
    "Regime": ("stickslip.model.analysis.regime", "Regime"),
    "continue_cycles": ("stickslip.model.cycles.continuation.cycles", "continue_cycles"),
    "Diagram": ("stickslip.model.cycles.continuation.diagram", "Diagram"),
    "floquet": ("stickslip.model.cycles.floquet", "floquet"),
    "sweep": ("stickslip.studies", "sweep"),
    "record": ("stickslip.studies", "record"),
    "check": ("stickslip.studies", "check"),
}

__all__ = [
    "SYMBOLS",
    "Diagram",
    "ParamError",
    "Params",
    "Regime",
    "Result",
    "Status",
    "Units",
    "campbell",
    "check",
    "continue_cycles",
    "critical_speed",
    "eig",
    "floquet",
    "record",
    "simulate",
    "summarize",
    "sweep",
    "x_mode",
]  # the keys of _PUBLIC (a test checks)

if TYPE_CHECKING:
    from stickslip.model.analysis.regime import Regime, summarize
    from stickslip.model.analysis.stability import campbell, critical_speed, x_mode
    from stickslip.model.cycles.continuation.cycles import continue_cycles
    from stickslip.model.cycles.continuation.diagram import Diagram
    from stickslip.model.cycles.floquet import floquet
    from stickslip.model.description.params import ParamError, Params
    from stickslip.model.description.units import Units
    from stickslip.model.integration.simulate import Result, Status, simulate
    from stickslip.model.systems.layout import SYMBOLS
    from stickslip.studies import check, eig, record, sweep


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(f"module 'stickslip' has no attribute {name!r} (public: {', '.join(__all__)})")
    module, attr = _PUBLIC[name]
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return __all__
