"""The layout of docs/architecture.md, checked: one top-level package, subpackages that import
only what they may (no cycles, lazy imports included), no file over the size a reader can hold."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Longest module (lines); the issue asks for "about 400".
MAX_LINES = 420
#: model/'s subpackages from the bottom up (docs/architecture.md): each imports only those below it.
MODEL_LAYERS = ("description", "schemes", "systems", "analysis", "integration", "ensemble", "cycles")
#: What the model may never import: the viewers (and app/, which is above it).
VIEWERS = ("stickslip.app", "rerun", "viser", "trimesh")


#: app/'s rooms from the bottom up: a module may import its own room and the rooms below it, never
#: one above (docs/architecture.md). The root's modules are named one by one: the shared pieces
#: at the bottom, the commands that tie the rooms together at the top.
APP_ROOMS = (
    ("base", ("signals", "progress", "options", "paths", "version", "geometry", "brake", "sound")),
    ("recording", ("recording",)),
    ("sweep", ("sweep",)),
    ("continuation", ("continuation",)),
    ("live.scene", ("live.scene",)),
    ("live.panels", ("live.panels",)),
    ("live", ("live",)),
    ("commands", ("cli", "commands", "check_command", "reproduce")),
)


def app_room(module: str) -> int:
    """The rank of ``module``'s room in APP_ROOMS (the most specific prefix wins)."""
    rel = module.removeprefix("stickslip.app.")
    best = (-1, -1)
    for rank, (_, prefixes) in enumerate(APP_ROOMS):
        for pre in prefixes:
            if rel == pre or rel.startswith(pre + "."):
                best = max(best, (len(pre), rank))
    assert best[1] >= 0, f"{module} is in no room of APP_ROOMS"
    return best[1]


def _modules() -> dict[str, Path]:
    """Every module by its installed name: model/ and app/ as stickslip.model and stickslip.app,
    api/ as the top-level package stickslip itself."""
    out = {}
    for top in ("model", "app", "api"):
        for path in (ROOT / top).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[0] == "api":
                parts = parts[1:]
            if parts and parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(["stickslip", *parts])] = path
    return out


MODULES = _modules()


def _imports(path: Path) -> set[str]:
    """The stickslip modules ``path`` imports anywhere (function-level imports included)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("stickslip"):
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in MODULES)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("stickslip"))
    return {m for m in out if m in MODULES}


GRAPH = {name: _imports(path) - {name} for name, path in MODULES.items()}


def test_no_import_cycle_anywhere() -> None:
    done: set[str] = set()

    def visit(name: str, path: list[str]) -> None:
        for dep in sorted(GRAPH[name]):
            assert dep not in path, "import cycle: " + " -> ".join([*path[path.index(dep) :], dep])
            if dep not in done:
                visit(dep, [*path, dep])
        done.add(name)

    for name in sorted(GRAPH):
        visit(name, [name])


def test_model_subpackages_import_only_what_they_may() -> None:
    """Every model subpackage is a layer: it imports its own layer and those below, never above."""
    for name, deps in GRAPH.items():
        parts = name.split(".")
        if len(parts) < 4 or parts[1] != "model":  # model/__init__.py, model/jit.py
            continue
        assert parts[2] in MODEL_LAYERS, f"{name}: its subpackage is in no layer of MODEL_LAYERS"
        here = MODEL_LAYERS.index(parts[2])
        for dep in deps:
            sub = dep.split(".")[2] if dep.count(".") >= 3 else None
            assert sub is None or MODEL_LAYERS.index(sub) <= here, f"{name} imports {dep} (a layer above)"


def viewer_imports(root: Path) -> list[str]:
    """Every import of a viewer (VIEWERS) in any module under ``root``, at any depth and in any
    function: 'path: module'."""
    hits = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            else:
                continue
            hits += [f"{path.relative_to(root)}: {n}" for n in names if n.split(".")[0] in VIEWERS
                     or any(n == v or n.startswith(v + ".") for v in VIEWERS)]  # fmt: skip
    return hits


def test_model_imports_no_viewer() -> None:
    """model/ is the physics: no module in it, however deep, imports a viewer or app/."""
    assert not viewer_imports(ROOT / "model")


def test_the_viewer_scan_finds_a_planted_import(tmp_path: Path) -> None:
    """The scan above can fail: a viewer import planted three folders down, inside a function, is found."""
    deep = tmp_path / "model" / "a" / "b"
    deep.mkdir(parents=True)
    (tmp_path / "model" / "ok.py").write_text("import numpy\n")
    (deep / "planted.py").write_text(
        "def f():\n    import rerun as rr\n    from stickslip.app.cli import main\n"
    )
    assert viewer_imports(tmp_path / "model") == [
        "a/b/planted.py: rerun",
        "a/b/planted.py: stickslip.app.cli",
    ]


def test_app_rooms_import_nothing_above_them() -> None:
    upward = []
    for name, deps in GRAPH.items():
        if not name.startswith("stickslip.app."):
            continue
        here = app_room(name)
        upward += [
            f"{name} -> {d}" for d in sorted(deps) if d.startswith("stickslip.app.") and app_room(d) > here
        ]
    assert not upward, upward


def test_the_api_is_the_top() -> None:
    """`import stickslip` (api/) may use everything; nothing in model/ or app/ imports it."""
    api = {"stickslip", *(m for m in MODULES if m.startswith("stickslip.") and MODULES[m].parts[-2] == "api")}
    users = [f"{m} -> {d}" for m, deps in GRAPH.items() if m not in api for d in deps if d in api]
    assert not users, users


def test_mypy_sees_every_api_module() -> None:
    """typecheck/stickslip/ links each api/ module, so mypy checks it under its installed name."""
    for path in (ROOT / "api").glob("*.py"):
        link = ROOT / "typecheck" / "stickslip" / path.name
        assert link.is_symlink() and link.resolve() == path.resolve(), f"no typecheck link: api/{path.name}"


def test_nothing_imports_the_command_line() -> None:
    """Subcommand modules are called by cli, never the other way round (cli is the top)."""
    assert not [m for m, deps in GRAPH.items() if "stickslip.app.cli" in deps]


def test_every_package_folder_is_in_the_wheel() -> None:
    """pyproject's `packages` lists every folder with an __init__.py: a missing one is a module
    that a wheel (or a plain `pip install .`) silently lacks."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {
        "stickslip." + ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("model", "app")
        for init in (ROOT / top).rglob("__init__.py")
    } | {"stickslip"}  # api/ is the top-level package
    assert (ROOT / "api" / "__init__.py").is_file()
    assert listed == folders, (sorted(folders - listed), sorted(listed - folders))


def test_no_module_is_too_long() -> None:
    long = {
        str(p.relative_to(ROOT)): n
        for p in MODULES.values()
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert not long, long


def test_one_top_level_package_and_no_bare_model_import(tmp_path: Path) -> None:
    """The distribution installs `stickslip` only; outside the repository `import model` fails."""
    code = (
        "import importlib.util as u, stickslip, stickslip.model.systems.build as b, stickslip.app.cli as c; "
        "print(all(u.find_spec(m) is None for m in ('model', 'app', 'api')), b.__file__, c.__file__, "
        "stickslip.__file__)"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    no_bare, build_file, cli_file, api_file = out.stdout.split()
    assert no_bare == "True"
    assert Path(api_file) == ROOT / "api" / "__init__.py"
    assert Path(build_file) == ROOT / "model" / "systems" / "build.py"  # the repository's folders
    assert Path(cli_file) == ROOT / "app" / "cli.py"


@pytest.mark.parametrize("word", ["exec(", "__code__", "FunctionType(", ".py_func"])
def test_no_code_generation_or_cloning_in_the_model(word: str) -> None:
    hits = [str(p.relative_to(ROOT)) for p in (ROOT / "model").rglob("*.py") if word in p.read_text()]
    assert not hits, hits


def test_test_modules_share_helpers_only_through_helper_modules() -> None:
    """A test module imports shared helpers from tests/helpers.py, tests/browser.py or conftest.py,
    never from another test module (whose fixtures and tests would be collected twice)."""
    shared = {"tests.helpers", "tests.browser", "tests.conftest"}
    bad = []
    for path in sorted((ROOT / "tests").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("tests."):
                if node.module not in shared:
                    bad.append(f"{path.name}: from {node.module} import ...")
    assert not bad, bad


#: Imported only where they are used (docs/architecture.md, "Imports inside functions"): each
#: costs 0.1-0.4 s on top of `stickslip --help`'s 0.6 s here, 1.3 s all together.
HEAVY = ("rerun", "viser", "trimesh", "matplotlib", "dask", "distributed", "pyarrow", "playwright")


def function_level_imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import inside a function of ``path``; ``from X import y`` names X.y
    where that is a module of ours, else X."""
    out = []
    for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                out += [(node.lineno, a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                subs = [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in MODULES]
                out += [(node.lineno, m) for m in subs] or [(node.lineno, node.module)]
    return sorted(set(out))


def start_up_modules() -> set[str]:
    """The modules `stickslip --help` has loaded once its parser is built."""
    code = "import sys; import stickslip.app.cli as c; c.build_parser(); print(*sorted(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def top_level_imports(path: Path) -> set[str]:
    """What importing ``path`` imports (its module-level statements, not TYPE_CHECKING blocks)."""
    out: set[str] = set()
    body = list(ast.parse(path.read_text(encoding="utf-8")).body)
    while body:
        node = body.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            body += node.orelse
        elif isinstance(node, ast.If | ast.Try):
            body += [*node.body, *node.orelse, *getattr(node, "finalbody", [])]
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in MODULES)
    return out


def brings_in_heavy(module: str, seen: set[str] | None = None) -> bool:
    """True if importing ``module`` (one of ours, or a third party) loads a HEAVY one."""
    if module.split(".")[0] in HEAVY:
        return True
    if module not in MODULES:
        return False
    seen = set() if seen is None else seen
    seen.add(module)
    parents = [".".join(module.split(".")[:i]) for i in range(2, module.count(".") + 1)]
    deps = top_level_imports(MODULES[module]) | {p for p in parents if p in MODULES}
    return any(brings_in_heavy(d, seen) for d in deps - seen)


def deferral_faults(paths: dict[str, Path], loaded: set[str]) -> list[str]:
    """Function-level imports that keep nothing out of start-up. One is justified only if its
    module is not loaded by `stickslip --help` and either the importer is a module `--help` loads
    (every module kept out of it counts) or the import brings in a HEAVY one (rerun for a
    recording, matplotlib for a PNG, Dask for a cluster: kept out of the commands that need none)."""
    faults = []
    for name, path in sorted(paths.items()):
        for line, mod in function_level_imports(path):
            if mod in loaded or not (name in loaded or brings_in_heavy(mod)):
                where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
                faults.append(f"{where}:{line}: {mod}")
    return faults


def test_imports_inside_functions_are_the_measured_ones() -> None:
    """app/ and model/ import inside a function only what keeps `stickslip --help` fast: no
    deferred import of a module that start-up loads anyway (numpy, options, params, ...)."""
    loaded = start_up_modules()
    assert "stickslip.app.commands" in loaded and "rerun" not in loaded
    paths = {n: p for n, p in MODULES.items() if n.startswith(("stickslip.app", "stickslip.model"))}
    faults = deferral_faults(paths, loaded)
    assert not faults, "hoist these to the module's top:\n" + "\n".join(faults)


def test_the_deferral_scan_finds_a_pointless_one(tmp_path: Path) -> None:
    """The scan above can fail: a function-level numpy import in a start-up module is a fault,
    a deferred rerun is not."""
    planted = tmp_path / "planted.py"
    planted.write_text("def f():\n    import numpy\n    import rerun\n")
    faults = deferral_faults({"stickslip.app.planted": planted}, {"numpy", "stickslip.app.planted"})
    assert faults == ["planted.py:2: numpy"]
