"""Count the calls in the FD chunk's and right-hand side's LLVM IR (NRT_incref/decref above all).

Run:  NUMBA_CACHE_DIR=$(mktemp -d) .venv/bin/python benchmarks/fd_refcounts.py

Cached code cannot be inspected, hence the empty cache directory. Session 5 found the FD chunk
with 33 NRT_incref and 67 NRT_decref against 22 and 59 in the hand-written loop before issue 12
(the old tree's `model.fd.rk4_chunk`): reference counts of the arrays that the inline helpers
return (`stage`, `finish`, `axpy`, `accept`'s tuple), the lead on its 3.5 % slower step.
"""

from __future__ import annotations

import re
from collections import Counter

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import Simulator
from stickslip.model.systems import fd
from stickslip.model.systems.build import build


def main() -> None:
    Simulator(build(Params({"model": "fd", "p": 50})), sample_every=1000).advance(100)
    for name, dispatcher in (("fd.chunk", fd.chunk), ("fd.fd_rhs", fd.fd_rhs)):
        for ir in dispatcher.inspect_llvm().values():
            names = re.findall(r"call [^@]*@\"?([A-Za-z_][\w.$]*)", ir)
            calls = Counter(re.sub(r"\d+$", "", c)[:40] for c in names)
            top = ", ".join(f"{k} {v}" for k, v in calls.most_common(8))
            print(f"{name}: {sum(calls.values())} calls; {top}")


if __name__ == "__main__":
    main()
