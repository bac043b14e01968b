"""CI: the installed wheel holds the whole program (run by .ci/run from outside the repository).

Usage: ``VENV/bin/python wheel_check.py REPO``, in a folder outside REPO, with the wheel installed
non-editable in VENV. Every module of the `stickslip` package is imported and must come from VENV's
site-packages (none from REPO), then the commands that a missing package broke run from the wheel:
``run``, ``live --duration`` (recorded, the recording checked), ``replay``, ``continue --v 1:1.3`` and
``reproduce --quick``. Each command's wall time is printed; any failure exits 1.
"""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path


def modules_from_the_wheel(repo: Path) -> int:
    """Import every stickslip module; each must live in this venv's site-packages."""
    site = Path(sysconfig.get_paths()["purelib"]).resolve()
    import stickslip

    names = [m.name for m in pkgutil.walk_packages(stickslip.__path__, "stickslip.")]
    for name in names:
        mod = importlib.import_module(name)
        where = Path(mod.__file__ or "").resolve()
        if repo in where.parents or site not in where.parents:
            raise SystemExit(f"wheel check: {name} comes from {where}, not from the wheel in {site}")
    return len(names)


def stickslip(*argv: str, timeout: float = 900) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).parent / "stickslip"
    t0 = time.perf_counter()
    r = subprocess.run([str(exe), *argv], capture_output=True, text=True, timeout=timeout)
    print(f"wheel check: stickslip {' '.join(argv)}: exit {r.returncode}, {time.perf_counter() - t0:.1f} s")
    if r.returncode != 0:
        raise SystemExit(f"wheel check: stickslip {argv[0]} failed:\n{r.stderr[-3000:]}")
    return r


def main() -> None:
    repo = Path(sys.argv[1]).resolve()
    if repo in Path.cwd().resolve().parents or Path.cwd().resolve() == repo:
        raise SystemExit("wheel check: run it from outside the repository")
    print(f"wheel check: {modules_from_the_wheel(repo)} modules, all from the wheel")
    # run first: it compiles the kernels into the wheel's numba cache, so that live's --duration
    # (wall seconds from the server's start) is spent simulating and recording, not compiling
    stickslip("run", "--t-end", "5", "--out", "run.rrd")
    stickslip("live", "--port", "0", "--duration", "10", "--record", "live.rrd")
    summary = json.loads(stickslip("check", "live.rrd", "--json").stdout)
    if summary.get("status") != "ok":
        raise SystemExit(f"wheel check: the live recording reads as {summary.get('status')}")
    stickslip("replay", "live.rrd", "--port", "0", "--duration", "3")
    diagram = json.loads(stickslip("continue", "--v", "1:1.3", "--sweeps", "0", "--json").stdout)
    if diagram["hopf_speed"] is None:
        raise SystemExit("wheel check: continue --v 1:1.3 found no Hopf point")
    stickslip("reproduce", "--quick", "--out", "paper")
    table = Path("paper/paper-vs-stickslip.md").read_text()
    if "fig8_extended.png" not in {p.name for p in Path("paper").iterdir()} or "not made" in table:
        raise SystemExit("wheel check: reproduce did not make the extended Fig. 8")
    print("wheel check: ok")


if __name__ == "__main__":
    main()
